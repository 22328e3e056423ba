<!-- A nodelet manager; the nodelets loaded into it share its process and pass clouds by pointer
     (between managers they are serialized, as over a network). -->
<launch>
  <arg name="name" doc="Name of the manager"/>
  <arg name="num_worker_threads" default="4" doc="Worker threads of the manager"/>
  <arg name="machine" default="" doc="Machine (a &lt;machine&gt; tag of the including file) to run the manager on; empty = the default machine"/>
  <node pkg="nodelet" type="nodelet" name="$(arg name)" args="manager" output="screen" machine="$(arg machine)">
    <param name="num_worker_threads" value="$(arg num_worker_threads)"/>
  </node>
</launch>

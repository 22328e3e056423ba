<!-- A nodelet manager; the chain's nodelets share its process and pass clouds by pointer. -->
<launch>
  <arg name="name" doc="Name of the manager"/>
  <arg name="num_worker_threads" default="4" doc="Worker threads of the manager"/>
  <node pkg="nodelet" type="nodelet" name="$(arg name)" args="manager" output="screen">
    <param name="num_worker_threads" value="$(arg num_worker_threads)"/>
  </node>
</launch>

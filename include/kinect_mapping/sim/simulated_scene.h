#pragma once
/// A simulated Kinect v1 in a procedurally built room: the data source when no camera is attached.
/// World frame: z up, the room spans x in [-3, 3], y in [-2.5, 2.5], z in [0, 2.6] m.
/// Camera poses are optical-frame (z forward, x right, y down).
/// This header gathers the parts: the scene, the room, the path through it, the sensor model and
/// the renderer.
#include <kinect_mapping/sim/path.h>
#include <kinect_mapping/sim/renderer.h>
#include <kinect_mapping/sim/room.h>
#include <kinect_mapping/sim/scene.h>
#include <kinect_mapping/sim/sensor_model.h>

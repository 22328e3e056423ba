#pragma once
/// The simulated Kinect's room. World frame: z up, the room spans x in [-3, 3], y in [-2.5, 2.5],
/// z in [0, 2.6] m.
#include <kinect_mapping/sim/scene.h>

namespace kinect_mapping
{
/// The default room: walls, floor, ceiling, two bookshelves with books, tables with boxes, a
/// cabinet, crates (some rotated), a pillar, posters, a door, and turned clutter (a folding screen,
/// chairs, an armchair, plants, cushions, a bench) so that every view of the scripted path
/// constrains all six degrees of freedom. Same seed, same room.
SimulatedScene makeIndoorRoom(unsigned seed = 1);

/// A bare flat wall, the plane x = 0 facing +x, 10 m wide and 8 m high around z = 1.5 (for
/// calibrationWallPose): what a depth camera is calibrated against.
SimulatedScene makeCalibrationWall(unsigned seed = 1);
}  // namespace kinect_mapping

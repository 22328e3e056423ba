#pragma once
/// The simulated Kinect's scripted hand-held path through the room of room.h.
#include <kinect_mapping/types.h>

namespace kinect_mapping
{
/// Camera-to-world pose (optical frame: z forward, x right, y down) at time t (s) on the scripted
/// hand-held path: a smooth closed loop around the room's center looking outwards and down,
/// periodic with scriptedPathDuration().
Isometry scriptedCameraPose(double t_seconds);
/// Period of the scripted path (s).
double scriptedPathDuration();
}  // namespace kinect_mapping

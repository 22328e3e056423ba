#pragma once
// The check of the depth scale against the first depth images, before anything is written.
#include "camera.h"
#include "dataset.h"

namespace kinect_mapping
{
namespace tum_to_bag
{
// A wrong depth scale scales the whole scene: millimetres read as TUM's unit give a room a fifth
// of its size, the odometry tracks it and the trajectory is as far off. The median of the first
// frames tells the likely units before anything is written: a median a depth camera cannot
// measure is refused whatever the scale, and an unusual one when the scale is only the default
// and another common scale puts the median where a room's is.
void checkDepthScale(const Dataset& dataset, const Camera& camera);
}  // namespace tum_to_bag
}  // namespace kinect_mapping

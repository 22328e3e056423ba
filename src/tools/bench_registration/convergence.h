#pragma once
// The stopping rules every method gets.
namespace kinect_mapping
{
namespace bench
{
namespace registration
{
// One iteration cap and one pair of update tolerances for every method (PCL and Open3D express
// them differently; see the conversions at each call).
// PCL's own default is 10 iterations, Open3D's 30; frame-to-frame ICP that needs more is lost anyway.
extern int g_max_iterations;  // --iterations
constexpr double kTranslationTolerance = 5e-4;  // m
constexpr double kRotationTolerance = 5e-4;     // rad
}  // namespace registration
}  // namespace bench
}  // namespace kinect_mapping

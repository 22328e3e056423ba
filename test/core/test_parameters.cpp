// The parameter readers' checks of values that are only invalid together (parameters.h): a range
// whose minimum is not below its maximum, read at start or as one dynamic_reconfigure request;
// and renamed parameters and sections, still read under their former names.
#include <map>
#include <string>

#include <gtest/gtest.h>

#include <kinect_mapping/parameters.h>
#include <kinect_mapping/pipeline.h>

using namespace kinect_mapping;

namespace
{
// Doubles by name; nothing else.
class Doubles : public ParameterSource
{
public:
  explicit Doubles(std::map<std::string, double> values) : values_(std::move(values)) {}
  bool get(const std::string& name, double* value) const override
  {
    const auto it = values_.find(name);
    if (it == values_.end()) return false;
    *value = it->second;
    return true;
  }
  bool get(const std::string&, int*) const override { return false; }
  bool get(const std::string&, bool*) const override { return false; }
  bool get(const std::string&, std::string*) const override { return false; }
  bool get(const std::string&, std::vector<double>*) const override { return false; }

private:
  std::map<std::string, double> values_;
};
}  // namespace

TEST(Parameters, DepthRangeWithMinimumAboveMaximumIsRejectedNamingBoth)
{
  DepthToCloudSettings settings;
  const auto problems = readDepthToCloudSettings(Doubles({{"min_depth", 5.0}, {"max_depth", 3.0}}), &settings);
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_NE(problems[0].find("min_depth = 5.000000 and max_depth = 3.000000"), std::string::npos) << problems[0];
  EXPECT_NE(problems[0].find("using 0.300000 and 8.000000"), std::string::npos) << problems[0];
  EXPECT_DOUBLE_EQ(settings.min_depth, 0.3);
  EXPECT_DOUBLE_EQ(settings.max_depth, 8.0);
}

TEST(Parameters, RangeEndsAreCheckedAgainstTheOtherEndsNewValue)
{
  DepthToCloudSettings settings;
  // Both ends moved past the old maximum together: valid.
  EXPECT_TRUE(readDepthToCloudSettings(Doubles({{"min_depth", 9.0}, {"max_depth", 10.0}}), &settings).empty());
  EXPECT_DOUBLE_EQ(settings.min_depth, 9.0);
  EXPECT_DOUBLE_EQ(settings.max_depth, 10.0);
  // One end alone against the other's current value; the settings stay as they were.
  const auto problems = readDepthToCloudSettings(Doubles({{"max_depth", 9.0}}), &settings);
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_NE(problems[0].find("min_depth = 9.000000 and max_depth = 9.000000"), std::string::npos) << problems[0];
  EXPECT_DOUBLE_EQ(settings.min_depth, 9.0);
  EXPECT_DOUBLE_EQ(settings.max_depth, 10.0);
}

TEST(Parameters, DownsampleRangeWithMinimumAboveMaximumIsRejected)
{
  DownsampleSettings settings;
  settings.voxel_size = 0.02;
  const auto problems =
      readDownsampleSettings(Doubles({{"min_range", 3.0}, {"max_range", 1.0}, {"voxel_size", 0.05}}), &settings);
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_NE(problems[0].find("min_range = 3.000000 and max_range = 1.000000"), std::string::npos) << problems[0];
  EXPECT_DOUBLE_EQ(settings.min_range, 0.3);
  EXPECT_DOUBLE_EQ(settings.max_range, 4.5);
  // The valid value of the same read is kept.
  EXPECT_DOUBLE_EQ(settings.voxel_size, 0.05);
}

TEST(Parameters, AnInvalidEndIsReportedOnItsOwn)
{
  DepthToCloudSettings settings;
  const auto problems = readDepthToCloudSettings(Doubles({{"max_depth", -1.0}}), &settings);
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_NE(problems[0].find("parameter max_depth = -1.000000 is outside"), std::string::npos) << problems[0];
  EXPECT_DOUBLE_EQ(settings.max_depth, 8.0);
}

TEST(Parameters, ARenamedSectionIsReadUnderItsFormerNameWhereTheNewOneIsUnset)
{
  const Doubles source({{"registration/min_fitness", 0.55},
                        {"registration/max_translation", 0.9},
                        {"odometry/max_translation", 0.4},
                        {"registration/icp/rotation_tolerance", 0.002}});
  OdometrySettings settings;
  EXPECT_TRUE(readOdometrySettings(SectionParameters(source, "odometry", "registration"), &settings).empty());
  EXPECT_DOUBLE_EQ(settings.min_fitness, 0.55);
  EXPECT_DOUBLE_EQ(settings.max_translation, 0.4);  // the new name wins
  EXPECT_DOUBLE_EQ(settings.icp.rotation_tolerance_rad, 0.002);  // a former name in a former section

  OdometrySettings without_former;
  readOdometrySettings(SectionParameters(source, "odometry"), &without_former);
  EXPECT_DOUBLE_EQ(without_former.min_fitness, OdometrySettings().min_fitness);
  EXPECT_DOUBLE_EQ(without_former.max_translation, 0.4);
}

TEST(Parameters, PipelineSettingsReadTheOdometrySectionAndItsFormerName)
{
  PipelineSettings current, former;
  readPipelineSettings(Doubles({{"odometry/min_fitness", 0.61}}), &current);
  readPipelineSettings(Doubles({{"registration/min_fitness", 0.62}}), &former);
  EXPECT_DOUBLE_EQ(current.odometry.min_fitness, 0.61);
  EXPECT_DOUBLE_EQ(former.odometry.min_fitness, 0.62);
}

// Loops are checked as the odometry's registrations are, unless the loop-closure section says
// otherwise: the live map accumulator reads only its own section.
TEST(Parameters, LoopClosureVerifiesAsTheOdometryUnlessItsSectionSetsItsOwn)
{
  PipelineSettings inherited, own;
  readPipelineSettings(Doubles({{"odometry/verification/min_overlap", 0.7}}), &inherited);
  readPipelineSettings(Doubles({{"odometry/verification/min_overlap", 0.7},
                                {"map_accumulator/loop_closure/verification/min_overlap", 0.8}}),
                       &own);
  EXPECT_DOUBLE_EQ(inherited.odometry.verification.min_overlap, 0.7);
  EXPECT_DOUBLE_EQ(inherited.loop_closure.verification.min_overlap, 0.7);
  EXPECT_DOUBLE_EQ(own.odometry.verification.min_overlap, 0.7);
  EXPECT_DOUBLE_EQ(own.loop_closure.verification.min_overlap, 0.8);
  EXPECT_NE(VerificationSettings().min_overlap, 0.7);
}

int main(int argc, char** argv)
{
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}

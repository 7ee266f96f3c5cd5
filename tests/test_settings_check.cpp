// One way to check settings (pivotal/cal/settings_check.h) and the name
// tables of enumerations (pivotal/cal/names.h).
#include <gtest/gtest.h>

#include <stdexcept>

#include "pivotal/cal/names.h"
#include "pivotal/cal/pivot.h"
#include "pivotal/cal/settings_check.h"
#include "pivotal/cal/simulate.h"

namespace pivotal::cal {
namespace {

TEST(SettingsCheck, ProblemNamesItsKeyAndSection) {
  const SettingProblem own{"dwell_tolerance_mm", "must be > 0 mm", "dwell tolerance"};
  EXPECT_EQ(own.key(), "dwell_tolerance_mm");
  EXPECT_EQ(own.section(), "");
  EXPECT_EQ(own.text(), "dwell tolerance must be > 0 mm");
  SettingProblems all;
  addNested(all, "surface", {{"trim_fraction", "must be in [0, 0.9)"}});
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].field, "surface/trim_fraction");
  EXPECT_EQ(all[0].key(), "trim_fraction");
  EXPECT_EQ(all[0].section(), "surface");
  EXPECT_EQ(all[0].text(), "trim_fraction must be in [0, 0.9)");
}

TEST(SettingsCheck, RequireValidListsEveryProblem) {
  EXPECT_NO_THROW(requireValid({}));
  const SettingProblems two{{"a_mm", "must be > 0"}, {"b", "must be >= 1", "the b"}};
  try {
    requireValid(two, "ctx");
    FAIL() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "ctx: a_mm must be > 0; the b must be >= 1");
  }
  try {
    requireValid(two);
    FAIL() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "a_mm must be > 0; the b must be >= 1");
  }
}

TEST(SettingsCheck, PivotOptionsListEveryProblemByKey) {
  EXPECT_TRUE(PivotOptions{}.check().empty());
  PivotOptions o;
  o.threshold_mm = -1;
  o.hypotheses = 0;
  o.slip_tolerance_mm = 0;
  const SettingProblems p = o.check();
  ASSERT_EQ(p.size(), 3u);
  EXPECT_EQ(p[0].field, "threshold_mm");
  EXPECT_EQ(p[1].field, "hypotheses");
  EXPECT_EQ(p[2].field, "slip_tolerance_mm");
  EXPECT_EQ(p[0].text(), "threshold_mm must be >= 0 (0: derived from the data)");
  EXPECT_THROW(calibratePivot({}, o), std::invalid_argument);
  PivotSimOptions s;
  EXPECT_TRUE(s.check().empty());
  s.samples = 0;
  s.outlier_min_mm = 10;
  s.outlier_max_mm = 5;
  ASSERT_EQ(s.check().size(), 2u);
  EXPECT_EQ(s.check()[1].field, "outlier_max_mm");
}

TEST(Names, TableReadBothWays) {
  EXPECT_STREQ(toString(PivotMethod::kTwoStep), "two-step");
  EXPECT_EQ(parsePivotMethod("sphere"), PivotMethod::kSphere);
  EXPECT_FALSE(parsePivotMethod("Sphere").has_value());
  EXPECT_EQ(nameIn(kPivotMethodNames, PivotMethod::kLeastSquares), std::string("lsq"));
  EXPECT_EQ(valueIn(kPivotMethodNames, "robust"), PivotMethod::kRobust);
  EXPECT_EQ(joinNames(namesIn(kPivotMethodNames), ", ", " or "), "robust, lsq, two-step or sphere");
  EXPECT_EQ(joinNames(namesIn(kPivotMethodNames), "|", "|"), "robust|lsq|two-step|sphere");
  EXPECT_EQ(joinNames({"mm"}, ", ", " or "), "mm");
  EXPECT_EQ(joinNames({}, ", ", " or "), "");
}

}  // namespace
}  // namespace pivotal::cal

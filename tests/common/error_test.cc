#include "common/error.h"

#include <gtest/gtest.h>

namespace primer {
namespace {

TEST(Error, ThrowUnlessConcatenatesTheMessage) {
  const double crank_length_m = -0.01;
  try {
    PRIMER_THROW_UNLESS(crank_length_m > 0, "LinkageModel: crank_length_m = ", crank_length_m,
                        ", must be > 0");
    FAIL() << "expected primer::Error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "LinkageModel: crank_length_m = -0.01, must be > 0");
  }
}

TEST(Error, ThrowUnlessPassesWhenConditionHolds) {
  EXPECT_NO_THROW(PRIMER_THROW_UNLESS(1 + 1 == 2, "never"));
}

TEST(Error, IsARuntimeError) {
  EXPECT_THROW(PRIMER_THROW("x"), std::runtime_error);
}

TEST(SourceLocation, FormatsKnownParts) {
  EXPECT_EQ((SourceLocation{"a.yaml", 3, 7}).ToString(), "a.yaml:3:7");
  EXPECT_EQ((SourceLocation{"a.yaml", 3, 0}).ToString(), "a.yaml:3");
  EXPECT_EQ((SourceLocation{"", 0, 0}).ToString(), "<input>");
}

TEST(ErrorDeathTest, DemandAborts) {
  EXPECT_DEATH(PRIMER_DEMAND(1 == 2), "1 == 2");
}

}  // namespace
}  // namespace primer

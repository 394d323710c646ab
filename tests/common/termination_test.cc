#include "common/termination.h"

#include <gtest/gtest.h>

#include "common/error.h"

namespace primer {
namespace {

TEST(Termination, RoundTripsEveryValue) {
  for (Termination t : {Termination::kNotRun, Termination::kConverged,
                        Termination::kIterationLimit, Termination::kNoProgress,
                        Termination::kNumericalFailure, Termination::kInfeasible}) {
    EXPECT_EQ(TerminationFromString(ToString(t)), t);
  }
}

TEST(Termination, UnknownNameListsTheValidOnes) {
  try {
    TerminationFromString("done");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'done' is not one of: not_run, converged"),
                      std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace primer

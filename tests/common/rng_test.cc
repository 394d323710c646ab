#include "common/rng.h"

#include <cstdlib>

#include <gtest/gtest.h>

#include "common/error.h"

namespace primer {
namespace {

TEST(Rng, TwoEnginesFromTheSameSeedAgreeBitwise) {
  auto a = MakeRng(3);
  auto b = MakeRng(3);
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(a(), b());
}

TEST(Rng, StreamsDiffer) {
  auto a = MakeRng(0);
  auto b = MakeRng(1);
  EXPECT_NE(a(), b());
}

TEST(Rng, SeedFromEnvironment) {
  const char* old = std::getenv("PRIMER_SEED");
  const std::string saved = old ? old : "";
  setenv("PRIMER_SEED", "42", 1);
  EXPECT_EQ(Seed(), 42u);
  setenv("PRIMER_SEED", "4x2", 1);
  EXPECT_THROW(Seed(), Error);
  if (old) {
    setenv("PRIMER_SEED", saved.c_str(), 1);
  } else {
    unsetenv("PRIMER_SEED");
  }
}

}  // namespace
}  // namespace primer

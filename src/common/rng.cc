#include "common/rng.h"

#include <cstdlib>
#include <string>

#include "common/error.h"

namespace primer {

std::uint64_t Seed() {
  const char* text = std::getenv("PRIMER_SEED");
  if (text == nullptr || *text == '\0') return kDefaultSeed;
  const std::string value(text);
  PRIMER_THROW_UNLESS(value.find_first_not_of("0123456789") == std::string::npos &&
                          value.size() <= 19,
                      "PRIMER_SEED = '", value, "', must be a non-negative decimal integer");
  return std::stoull(value);
}

std::mt19937_64 MakeRng(std::uint64_t stream) {
  return std::mt19937_64(Seed() + 0x9E3779B97F4A7C15ull * stream);
}

}  // namespace primer

#pragma once

/// @file
/// The only source of pseudo-random numbers in primer: fixed seed by default, so that two
/// single-threaded runs are bitwise identical.

#include <cstdint>
#include <random>

namespace primer {

/// The default seed, used unless the environment variable PRIMER_SEED overrides it.
inline constexpr std::uint64_t kDefaultSeed = 20240521;

/// The seed in effect: PRIMER_SEED (a decimal integer) if set and valid, else kDefaultSeed.
/// @throws primer::Error if PRIMER_SEED is set but is not a non-negative integer.
std::uint64_t Seed();

/// A std::mt19937_64 seeded with Seed() (plus `stream`, to give independent streams).
std::mt19937_64 MakeRng(std::uint64_t stream = 0);

}  // namespace primer

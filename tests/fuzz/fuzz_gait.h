#pragma once

// Shared by the linkage fuzz targets: compiles a mechanism and runs a short gait through every
// public output, so that a loader bug surfacing only in the solver is found too.

#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <utility>

#include "common/error.h"

#include "linkage/gait.h"
#include "linkage/linkage.h"
#include "linkage/mechanism.h"

namespace primer::fuzz {

/// With PRIMER_FUZZ_VERBOSE=1 in the environment, prints why an input was rejected (to curate
/// the seed corpus: `PRIMER_FUZZ_VERBOSE=1 fuzz_replay_mechanism corpus/mechanism`).
inline void NoteRejected(const Error& error) {
  static const bool verbose = std::getenv("PRIMER_FUZZ_VERBOSE") != nullptr;
  if (verbose) std::fprintf(stderr, "  rejected: %s\n", error.what());
}

/// Samples per cycle: enough to cross dead points and branch switches, few enough that one
/// input stays in the millisecond range.
inline constexpr int kFuzzGaitSamples = 8;

/// Builds the Linkage (may throw primer::Error for a bad topology or no assembly), then a short
/// gait with parameter derivatives. A gait that cannot close is a status, not an error.
inline void RunShortGait(linkage::Mechanism mechanism) {
  const linkage::Linkage linkage(std::move(mechanism));
  linkage::LinkageWorkspace workspace(linkage);
  linkage::GaitOptions options;
  options.num_samples = kFuzzGaitSamples;
  linkage::Gait gait;
  const linkage::GaitSummary summary =
      linkage::ComputeGait(linkage, linkage.nominal_parameters(), options, &workspace, &gait);
  volatile std::size_t sink = summary.FullReport().size() + summary.BriefReport().size();
  (void)sink;
  static const bool verbose = std::getenv("PRIMER_FUZZ_VERBOSE") != nullptr;
  if (verbose) std::fprintf(stderr, "  gait: %s\n", summary.BriefReport().c_str());
}

}  // namespace primer::fuzz

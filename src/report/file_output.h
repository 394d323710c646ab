#pragma once

/// @file
/// Forwarder: the output layer lives in common/output.h (so that the design-study runner,
/// which sits below `report`, can use it too). New code should include common/output.h.

#include "common/output.h"

namespace primer::report {

/// primer::WriteFileAtomically (common/output.h): checked atomic write of one regular file.
using ::primer::WriteFileAtomically;

}  // namespace primer::report

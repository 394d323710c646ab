// Fuzz target: the expression language of mechanism files (linkage/expression.h), parsed over a
// few parameters of each dimension and, when it parses, evaluated with its gradient. Bad text
// must give primer::Error; anything else (crash, sanitizer report, other exception, hang) is a
// bug.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>

#include "common/eigen_types.h"
#include "common/error.h"
#include "fuzz_gait.h"
#include "linkage/expression.h"

namespace {

using primer::linkage::Dimension;
using primer::linkage::Expression;
using primer::linkage::ParameterInfo;

// L1, L2: lengths (m); alpha, beta: angles (rad). Values are non-trivial so that sqrt, division
// and tan see both signs.
std::optional<ParameterInfo> Lookup(std::string_view name) {
  if (name == "L1") return ParameterInfo{0, Dimension::kLength};
  if (name == "L2") return ParameterInfo{1, Dimension::kLength};
  if (name == "alpha") return ParameterInfo{2, Dimension::kAngle};
  if (name == "beta") return ParameterInfo{3, Dimension::kAngle};
  return std::nullopt;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const Expression expression =
        Expression::Parse(text, Lookup, primer::SourceLocation{"fuzz.yaml", 3, 7});
    primer::VectorX p(4);
    p << 0.035, -0.002, -0.26, 1.5707963267948966;
    double gradient[Expression::kMaxDependencies];
    volatile double value = expression.Evaluate(p, gradient);
    value = expression.Evaluate(p);
    (void)value;
  } catch (const primer::Error& error) {
    primer::fuzz::NoteRejected(error);  // rejected bad input: the usual, correct outcome
  }
  return 0;
}

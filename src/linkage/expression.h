#pragma once

/// @file
/// A tiny arithmetic expression language for mechanism files: link point coordinates given in
/// terms of named parameters, e.g. "-L3b*cos(alpha3) + L3c*sin(alpha3)".
///
/// Grammar (whitespace ignored, standard precedence, binary operators left-associative):
///   expr    := term (('+' | '-') term)*
///   term    := unary (('*' | '/') unary)*
///   unary   := ('-' | '+') unary | primary
///   primary := number | name | function '(' expr ')' | '(' expr ')'
///   number  := decimal, e.g. 1, 1.5, .5, 1e-3
///   name    := [A-Za-z_][A-Za-z0-9_]*
///   function: sin, cos, tan (angle -> number), sqrt (number -> number)
///
/// Values are SI (lengths in m, angles in rad). Every expression carries a Dimension, checked at
/// parse time so that a literal can never silently carry a length or angle unit.

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "common/eigen_types.h"
#include "common/error.h"

namespace primer::linkage {

/// Physical dimension of an expression. kAny is only the literal 0 (it unifies with anything).
enum class Dimension { kNumber, kLength, kAngle, kAny };

/// "number", "length", "angle" or "any".
std::string_view ToString(Dimension dimension);

/// What a parameter name resolves to.
struct ParameterInfo {
  /// Index into the parameter vector p (>= 0).
  int index = 0;
  /// Dimension of the parameter's value.
  Dimension dimension = Dimension::kNumber;
};

/// Returns the parameter for a name, or std::nullopt if the name is unknown. An empty function
/// means no names are known.
using ParameterLookup = std::function<std::optional<ParameterInfo>(std::string_view name)>;

/// A parsed, dimension-checked arithmetic expression over named parameters, stored as a flat
/// postfix program so that evaluation needs only a small fixed-size stack. Copyable; holds no
/// reference to the lookup or the source text after Parse.
class Expression {
 public:
  /// Most distinct parameters one expression may read (the gradient stack is sized by it).
  static constexpr int kMaxDependencies = 16;
  /// Deepest nesting of parentheses, unary operators and function calls, and deepest
  /// evaluation stack.
  static constexpr int kMaxDepth = 64;

  /// The literal 0 (dimension kAny, text "0").
  Expression();

  /// Parses `text`. `where` is where the text sits in its file (file, line and column of the
  /// scalar) and prefixes every message.
  /// @throws primer::Error on a syntax error (with the 1-based column in `text`), trailing
  ///   garbage, empty text, a non-finite or out-of-range number, an unknown parameter or
  ///   function, a dimension error, nesting deeper than kMaxDepth, or more than
  ///   kMaxDependencies parameters. The message is
  ///   "<where>: expression '<text>': <problem>", e.g.
  ///   "arm.yaml:12:9: expression 'L3x + 1': unknown parameter 'L3x'".
  static Expression Parse(std::string_view text, const ParameterLookup& lookup,
                          const SourceLocation& where);

  /// A constant, e.g. a plain YAML number for a coordinate: dimension kAny if value == 0,
  /// else kNumber. Its text is the shortest decimal that round-trips `value`.
  /// @throws primer::Error if `value` is not finite.
  static Expression Constant(double value);

  /// The dimension of the expression's value.
  Dimension dimension() const { return dimension_; }
  /// The text as given to Parse (or the decimal of a Constant).
  const std::string& text() const { return text_; }
  /// Sorted, unique parameter indices the expression reads (at most kMaxDependencies).
  const std::vector<int>& dependencies() const { return dependencies_; }

  /// Value at p. Precondition: p.size() > every index in dependencies(). Does not allocate.
  double Evaluate(const Eigen::Ref<const VectorX>& p) const;

  /// Value at p and its exact partial derivatives (forward mode) with respect to the
  /// dependencies: writes gradient[k] = d value / d p[dependencies()[k]] for
  /// k < dependencies().size(). Precondition as above; `gradient` may be null only if there
  /// are no dependencies. Does not allocate.
  double Evaluate(const Eigen::Ref<const VectorX>& p, double* gradient) const;

 private:
  enum class Op : std::uint8_t {
    kConstant,
    kParameter,
    kNegate,
    kAdd,
    kSubtract,
    kMultiply,
    kDivide,
    kSin,
    kCos,
    kTan,
    kSqrt,
  };
  // One postfix instruction. `value` is used by kConstant; `slot` (an index into
  // dependencies_) by kParameter.
  struct Node {
    Op op = Op::kConstant;
    int slot = 0;
    double value = 0.0;
  };
  friend class ExpressionParser;

  std::string text_;
  Dimension dimension_ = Dimension::kAny;
  std::vector<Node> nodes_;
  std::vector<int> dependencies_;
};

}  // namespace primer::linkage

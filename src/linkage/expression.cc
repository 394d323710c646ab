#include "linkage/expression.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <utility>

namespace primer::linkage {

std::string_view ToString(Dimension dimension) {
  switch (dimension) {
    case Dimension::kNumber:
      return "number";
    case Dimension::kLength:
      return "length";
    case Dimension::kAngle:
      return "angle";
    case Dimension::kAny:
      return "any";
  }
  return "unknown";
}

namespace {

bool IsNameStart(char c) { return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || c == '_'; }
bool IsDigit(char c) { return c >= '0' && c <= '9'; }
bool IsNameChar(char c) { return IsNameStart(c) || IsDigit(c); }
bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }

// A hint for the most likely mistake: a bare literal standing for a length or an angle.
std::string LiteralHint(Dimension a, Dimension b) {
  if (a == Dimension::kNumber && b != Dimension::kNumber) std::swap(a, b);
  if (b != Dimension::kNumber) return "";
  if (a == Dimension::kLength) return " (give lengths as parameters, not literals)";
  if (a == Dimension::kAngle) return " (give angles as parameters, not literals)";
  return "";
}

}  // namespace

// Recursive-descent parser that emits the postfix program directly and checks dimensions as it
// goes. Each Parse* function returns the dimension of what it emitted.
class ExpressionParser {
 public:
  ExpressionParser(std::string_view text, const ParameterLookup& lookup,
                   const SourceLocation& where)
      : text_(text), lookup_(lookup), where_(where) {}

  Expression Run() {
    Expression result;
    result.nodes_.clear();
    nodes_ = &result.nodes_;
    SkipSpace();
    if (position_ == text_.size()) Fail("empty expression");
    const Dimension dimension = ParseSum();
    SkipSpace();
    if (position_ != text_.size()) {
      Fail("unexpected '", text_[position_], "' at column ", Column());
    }
    result.text_ = std::string(text_);
    result.dimension_ = dimension;
    AssignSlots(&result);
    CheckStackDepth(result);
    return result;
  }

 private:
  using Op = Expression::Op;

  template <typename... Parts>
  [[noreturn]] void Fail(Parts&&... parts) const {
    PRIMER_THROW(where_.ToString(), ": expression '", text_, "': ", std::forward<Parts>(parts)...);
  }

  int Column() const { return static_cast<int>(position_) + 1; }

  void SkipSpace() {
    while (position_ < text_.size() && IsSpace(text_[position_])) ++position_;
  }

  // Skips whitespace; true (and consumes it) if the next character is c.
  bool Accept(char c) {
    SkipSpace();
    if (position_ < text_.size() && text_[position_] == c) {
      ++position_;
      return true;
    }
    return false;
  }

  void Emit(Op op, double value = 0.0, int slot = 0) {
    nodes_->push_back(Expression::Node{op, slot, value});
  }

  Dimension ParseSum() {
    Dimension left = ParseProduct();
    while (true) {
      SkipSpace();
      if (position_ >= text_.size()) return left;
      const char c = text_[position_];
      if (c != '+' && c != '-') return left;
      ++position_;
      const Dimension right = ParseProduct();
      if (left == Dimension::kAny) {
        left = right;
      } else if (right != Dimension::kAny && left != right) {
        if (c == '+') {
          Fail("cannot add ", ToString(left), " and ", ToString(right), LiteralHint(left, right));
        }
        Fail("cannot subtract ", ToString(right), " from ", ToString(left),
             LiteralHint(left, right));
      }
      Emit(c == '+' ? Op::kAdd : Op::kSubtract);
    }
  }

  Dimension ParseProduct() {
    Dimension left = ParseUnary();
    while (true) {
      SkipSpace();
      if (position_ >= text_.size()) return left;
      const char c = text_[position_];
      if (c != '*' && c != '/') return left;
      ++position_;
      const Dimension right = ParseUnary();
      left = c == '*' ? MultiplyDimension(left, right) : DivideDimension(left, right);
      Emit(c == '*' ? Op::kMultiply : Op::kDivide);
    }
  }

  // The literal 0 acts as a number in a product: number * X = X.
  Dimension MultiplyDimension(Dimension a, Dimension b) const {
    if (a == Dimension::kAny || a == Dimension::kNumber) return b == Dimension::kAny ? a : b;
    if (b == Dimension::kAny || b == Dimension::kNumber) return a;
    Fail("cannot multiply ", ToString(a), " by ", ToString(b));
  }

  // X / number = X; length / length = angle / angle = number. A literal 0 numerator takes the
  // denominator's dimension (0 / L is a number); a literal 0 denominator is an error.
  Dimension DivideDimension(Dimension a, Dimension b) const {
    if (b == Dimension::kAny) Fail("division by the literal 0");
    if (b == Dimension::kNumber) return a;
    if (a == Dimension::kAny || a == b) return Dimension::kNumber;
    Fail("cannot divide ", ToString(a), " by ", ToString(b));
  }

  // Counts one level of nesting (parentheses, unary operator or function call).
  struct DepthGuard {
    explicit DepthGuard(ExpressionParser* parser) : parser(parser) {
      if (++parser->depth_ > Expression::kMaxDepth) {
        parser->Fail("nested deeper than ", Expression::kMaxDepth, " at column ", parser->Column());
      }
    }
    ~DepthGuard() { --parser->depth_; }
    ExpressionParser* parser;
  };

  Dimension ParseUnary() {
    SkipSpace();
    if (position_ < text_.size() && (text_[position_] == '-' || text_[position_] == '+')) {
      const bool negate = text_[position_] == '-';
      ++position_;
      DepthGuard guard(this);
      const Dimension dimension = ParseUnary();
      if (negate) Emit(Op::kNegate);
      return dimension;
    }
    return ParsePrimary();
  }

  Dimension ParsePrimary() {
    SkipSpace();
    if (position_ >= text_.size()) {
      Fail("expected a number, parameter or '(' at column ", Column());
    }
    const char c = text_[position_];
    if (c == '(') {
      ++position_;
      DepthGuard guard(this);
      const Dimension dimension = ParseSum();
      ExpectClose();
      return dimension;
    }
    if (IsDigit(c) || c == '.') return ParseNumber();
    if (IsNameStart(c)) return ParseName();
    Fail("expected a number, parameter or '(' at column ", Column());
  }

  void ExpectClose() {
    if (!Accept(')')) Fail("expected ')' at column ", Column());
  }

  Dimension ParseNumber() {
    const std::size_t start = position_;
    const int column = Column();
    std::size_t end = start;
    while (end < text_.size() && IsDigit(text_[end])) ++end;
    bool has_digits = end > start;
    if (end < text_.size() && text_[end] == '.') {
      ++end;
      const std::size_t fraction = end;
      while (end < text_.size() && IsDigit(text_[end])) ++end;
      has_digits = has_digits || end > fraction;
    }
    if (!has_digits) Fail("malformed number at column ", column);
    if (end < text_.size() && (text_[end] == 'e' || text_[end] == 'E')) {
      std::size_t exponent = end + 1;
      if (exponent < text_.size() && (text_[exponent] == '+' || text_[exponent] == '-')) {
        ++exponent;
      }
      const std::size_t digits = exponent;
      while (exponent < text_.size() && IsDigit(text_[exponent])) ++exponent;
      if (exponent == digits) Fail("malformed exponent in number at column ", column);
      end = exponent;
    }
    double value = 0.0;
    const char* first = text_.data() + start;
    const char* last = text_.data() + end;
    const auto [ptr, error] = std::from_chars(first, last, value);
    if (error == std::errc::result_out_of_range) {
      Fail("number '", text_.substr(start, end - start), "' out of range at column ", column);
    }
    if (error != std::errc() || ptr != last) Fail("malformed number at column ", column);
    if (!std::isfinite(value)) Fail("number is not finite at column ", column);
    position_ = end;
    Emit(Op::kConstant, value);
    return value == 0.0 ? Dimension::kAny : Dimension::kNumber;
  }

  Dimension ParseName() {
    const std::size_t start = position_;
    const int column = Column();
    while (position_ < text_.size() && IsNameChar(text_[position_])) ++position_;
    const std::string_view name = text_.substr(start, position_ - start);
    if (Accept('(')) return ParseCall(name, column);
    std::optional<ParameterInfo> info;
    if (lookup_) info = lookup_(name);
    if (!info) Fail("unknown parameter '", name, "'");
    if (info->index < 0) Fail("parameter '", name, "' has invalid index ", info->index);
    Emit(Op::kParameter, 0.0, info->index);
    return info->dimension;
  }

  Dimension ParseCall(std::string_view name, int column) {
    Op op;
    if (name == "sin") {
      op = Op::kSin;
    } else if (name == "cos") {
      op = Op::kCos;
    } else if (name == "tan") {
      op = Op::kTan;
    } else if (name == "sqrt") {
      op = Op::kSqrt;
    } else {
      Fail("unknown function '", name, "' at column ", column, " (known: sin, cos, tan, sqrt)");
    }
    DepthGuard guard(this);
    const Dimension argument = ParseSum();
    ExpectClose();
    if (op == Op::kSqrt) {
      if (argument != Dimension::kNumber && argument != Dimension::kAny) {
        Fail("sqrt needs a number, got ", ToString(argument));
      }
    } else if (argument != Dimension::kAngle && argument != Dimension::kAny) {
      Fail(name, " needs an angle, got ", ToString(argument));
    }
    Emit(op);
    return Dimension::kNumber;
  }

  // Replaces parameter indices in kParameter nodes by slots into the sorted, unique
  // dependency list.
  void AssignSlots(Expression* result) const {
    std::vector<int>& dependencies = result->dependencies_;
    for (const Expression::Node& node : result->nodes_) {
      if (node.op == Op::kParameter) dependencies.push_back(node.slot);
    }
    std::sort(dependencies.begin(), dependencies.end());
    dependencies.erase(std::unique(dependencies.begin(), dependencies.end()), dependencies.end());
    if (dependencies.size() > static_cast<std::size_t>(Expression::kMaxDependencies)) {
      Fail("reads ", dependencies.size(), " parameters, at most ", Expression::kMaxDependencies,
           " allowed");
    }
    for (Expression::Node& node : result->nodes_) {
      if (node.op != Op::kParameter) continue;
      node.slot =
          static_cast<int>(std::lower_bound(dependencies.begin(), dependencies.end(), node.slot) -
                           dependencies.begin());
    }
  }

  void CheckStackDepth(const Expression& result) const {
    int depth = 0;
    for (const Expression::Node& node : result.nodes_) {
      switch (node.op) {
        case Op::kConstant:
        case Op::kParameter:
          ++depth;
          break;
        case Op::kAdd:
        case Op::kSubtract:
        case Op::kMultiply:
        case Op::kDivide:
          --depth;
          break;
        default:
          break;
      }
      if (depth > Expression::kMaxDepth) {
        Fail("too complex: needs an evaluation stack deeper than ", Expression::kMaxDepth);
      }
    }
    PRIMER_DEMAND(depth == 1);
  }

  std::string_view text_;
  const ParameterLookup& lookup_;
  const SourceLocation& where_;
  std::vector<Expression::Node>* nodes_ = nullptr;
  std::size_t position_ = 0;
  int depth_ = 0;
};

Expression::Expression() : text_("0"), nodes_{Node{Op::kConstant, 0, 0.0}} {}

Expression Expression::Parse(std::string_view text, const ParameterLookup& lookup,
                             const SourceLocation& where) {
  return ExpressionParser(text, lookup, where).Run();
}

Expression Expression::Constant(double value) {
  PRIMER_THROW_UNLESS(std::isfinite(value), "Expression::Constant: value = ", value,
                      ", must be finite");
  Expression result;
  result.nodes_[0].value = value;
  result.dimension_ = value == 0.0 ? Dimension::kAny : Dimension::kNumber;
  std::array<char, 32> buffer;
  const auto [end, error] = std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
  PRIMER_DEMAND(error == std::errc());
  result.text_.assign(buffer.data(), end);
  return result;
}

double Expression::Evaluate(const Eigen::Ref<const VectorX>& p) const {
  std::array<double, kMaxDepth> stack;
  int top = -1;  // index of the top of the stack
  for (const Node& node : nodes_) {
    switch (node.op) {
      case Op::kConstant:
        stack[++top] = node.value;
        break;
      case Op::kParameter:
        PRIMER_ASSERT(dependencies_[node.slot] < p.size());
        stack[++top] = p[dependencies_[node.slot]];
        break;
      case Op::kNegate:
        stack[top] = -stack[top];
        break;
      case Op::kAdd:
        --top;
        stack[top] += stack[top + 1];
        break;
      case Op::kSubtract:
        --top;
        stack[top] -= stack[top + 1];
        break;
      case Op::kMultiply:
        --top;
        stack[top] *= stack[top + 1];
        break;
      case Op::kDivide:
        --top;
        stack[top] /= stack[top + 1];
        break;
      case Op::kSin:
        stack[top] = std::sin(stack[top]);
        break;
      case Op::kCos:
        stack[top] = std::cos(stack[top]);
        break;
      case Op::kTan:
        stack[top] = std::tan(stack[top]);
        break;
      case Op::kSqrt:
        stack[top] = std::sqrt(stack[top]);
        break;
    }
  }
  PRIMER_ASSERT(top == 0);
  return stack[0];
}

double Expression::Evaluate(const Eigen::Ref<const VectorX>& p, double* gradient) const {
  // Forward mode: each stack entry carries its value and its partials with respect to the
  // n dependencies.
  const int n = static_cast<int>(dependencies_.size());
  PRIMER_ASSERT(n == 0 || gradient != nullptr);
  // Most coordinates in a mechanism file are a constant, a parameter or a negated one: those
  // without the stack machine (the same values and partials it gives).
  if (nodes_.size() == 1 && nodes_[0].op == Op::kConstant) return nodes_[0].value;
  if (nodes_.size() <= 2 && nodes_[0].op == Op::kParameter &&
      (nodes_.size() == 1 || nodes_[1].op == Op::kNegate)) {
    PRIMER_ASSERT(n == 1 && dependencies_[0] < p.size());
    const double x = p[dependencies_[0]];
    if (nodes_.size() == 1) {
      gradient[0] = 1.0;
      return x;
    }
    gradient[0] = -1.0;
    return -x;
  }
  std::array<double, kMaxDepth> value;
  std::array<std::array<double, kMaxDependencies>, kMaxDepth> partial;
  int top = -1;
  for (const Node& node : nodes_) {
    switch (node.op) {
      case Op::kConstant: {
        ++top;
        value[top] = node.value;
        std::fill_n(partial[top].begin(), n, 0.0);
        break;
      }
      case Op::kParameter: {
        ++top;
        PRIMER_ASSERT(dependencies_[node.slot] < p.size());
        value[top] = p[dependencies_[node.slot]];
        std::fill_n(partial[top].begin(), n, 0.0);
        partial[top][node.slot] = 1.0;
        break;
      }
      case Op::kNegate: {
        value[top] = -value[top];
        for (int k = 0; k < n; ++k) partial[top][k] = -partial[top][k];
        break;
      }
      case Op::kAdd:
      case Op::kSubtract: {
        --top;
        const double sign = node.op == Op::kAdd ? 1.0 : -1.0;
        value[top] += sign * value[top + 1];
        for (int k = 0; k < n; ++k) partial[top][k] += sign * partial[top + 1][k];
        break;
      }
      case Op::kMultiply: {
        --top;
        const double a = value[top];
        const double b = value[top + 1];
        value[top] = a * b;
        for (int k = 0; k < n; ++k) {
          partial[top][k] = partial[top][k] * b + a * partial[top + 1][k];
        }
        break;
      }
      case Op::kDivide: {
        --top;
        const double b = value[top + 1];
        const double quotient = value[top] / b;
        value[top] = quotient;
        for (int k = 0; k < n; ++k) {
          partial[top][k] = (partial[top][k] - quotient * partial[top + 1][k]) / b;
        }
        break;
      }
      case Op::kSin:
      case Op::kCos:
      case Op::kTan:
      case Op::kSqrt: {
        const double x = value[top];
        double derivative = 0.0;
        if (node.op == Op::kSin) {
          value[top] = std::sin(x);
          derivative = std::cos(x);
        } else if (node.op == Op::kCos) {
          value[top] = std::cos(x);
          derivative = -std::sin(x);
        } else if (node.op == Op::kTan) {
          const double t = std::tan(x);
          value[top] = t;
          derivative = 1.0 + t * t;
        } else {
          const double s = std::sqrt(x);
          value[top] = s;
          derivative = 0.5 / s;
        }
        for (int k = 0; k < n; ++k) partial[top][k] *= derivative;
        break;
      }
    }
  }
  PRIMER_ASSERT(top == 0);
  std::copy_n(partial[0].begin(), n, gradient);
  return value[0];
}

}  // namespace primer::linkage

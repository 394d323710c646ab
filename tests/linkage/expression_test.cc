#include "linkage/expression.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <map>
#include <new>
#include <random>
#include <string>
#include <vector>

#include "common/error.h"
#include "common/rng.h"
#include "support/derivative_check.h"

// Counts every heap allocation made through global operator new, so that the no-allocation
// test also catches standard-library allocations (Eigen's guard sees only Eigen's own).
namespace {
long g_allocation_count = 0;
}  // namespace

// GCC cannot see that every replaced operator delete pairs with this operator new.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t size) {
  ++g_allocation_count;
  if (void* pointer = std::malloc(size == 0 ? 1 : size)) return pointer;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return ::operator new(size); }
void operator delete(void* pointer) noexcept { std::free(pointer); }
void operator delete[](void* pointer) noexcept { std::free(pointer); }
void operator delete(void* pointer, std::size_t) noexcept { std::free(pointer); }
void operator delete[](void* pointer, std::size_t) noexcept { std::free(pointer); }
#pragma GCC diagnostic pop

namespace primer::linkage {
namespace {

// Gradients are exact, so they match central differences to the differencing error, which is
// far below 1e-7 relative for these well-scaled expressions.
constexpr double kGradientRelativeTolerance = 1e-7;
constexpr double kGradientAbsoluteTolerance = 1e-9;
// Values are computed by the same floating-point operations in a different order.
constexpr double kValueTolerance = 1e-14;

const SourceLocation kWhere{"arm.yaml", 12, 9};

// Parameters of a test mechanism, in SI units.
struct TestParameter {
  const char* name;
  int index;
  Dimension dimension;
  double value;
};
constexpr TestParameter kParameters[] = {
    {"L1", 0, Dimension::kLength, 0.3},   {"L2", 1, Dimension::kLength, 0.2},
    {"alpha", 2, Dimension::kAngle, 0.5}, {"beta", 3, Dimension::kAngle, -0.25},
    {"k", 4, Dimension::kNumber, 2.5},    {"L3b", 5, Dimension::kLength, 0.12},
    {"L3c", 6, Dimension::kLength, 0.07}, {"alpha3", 7, Dimension::kAngle, 1.1},
};
constexpr int kNumParameters = 8;

std::optional<ParameterInfo> Lookup(std::string_view name) {
  for (const TestParameter& parameter : kParameters) {
    if (name == parameter.name) return ParameterInfo{parameter.index, parameter.dimension};
  }
  return std::nullopt;
}

VectorX NominalParameters() {
  VectorX p(kNumParameters);
  for (const TestParameter& parameter : kParameters) p[parameter.index] = parameter.value;
  return p;
}

Expression Parse(std::string_view text) { return Expression::Parse(text, Lookup, kWhere); }

// The message of the primer::Error that parsing `text` throws, or "" if it does not throw.
std::string ParseError(std::string_view text, const ParameterLookup& lookup = Lookup) {
  try {
    Expression::Parse(text, lookup, kWhere);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(Expression, DimensionToStringNamesEachValue) {
  EXPECT_EQ(ToString(Dimension::kNumber), "number");
  EXPECT_EQ(ToString(Dimension::kLength), "length");
  EXPECT_EQ(ToString(Dimension::kAngle), "angle");
  EXPECT_EQ(ToString(Dimension::kAny), "any");
}

TEST(Expression, DefaultIsTheLiteralZero) {
  const Expression zero;
  EXPECT_EQ(zero.dimension(), Dimension::kAny);
  EXPECT_EQ(zero.text(), "0");
  EXPECT_TRUE(zero.dependencies().empty());
  EXPECT_EQ(zero.Evaluate(NominalParameters()), 0.0);
}

TEST(Expression, ConstantHasNumberDimensionUnlessZero) {
  const Expression half = Expression::Constant(0.5);
  EXPECT_EQ(half.dimension(), Dimension::kNumber);
  EXPECT_EQ(half.text(), "0.5");
  EXPECT_EQ(half.Evaluate(VectorX()), 0.5);
  EXPECT_EQ(Expression::Constant(0.0).dimension(), Dimension::kAny);
  EXPECT_EQ(Expression::Constant(-0.0).dimension(), Dimension::kAny);
}

TEST(Expression, ConstantRejectsNonFiniteValues) {
  EXPECT_THROW(Expression::Constant(std::nan("")), Error);
  EXPECT_THROW(Expression::Constant(INFINITY), Error);
}

TEST(Expression, EvaluatesToHandComputedValues) {
  const VectorX p = NominalParameters();
  struct Case {
    const char* text;
    double expected;
  };
  const Case cases[] = {
      {"1 + 2*3", 7.0},
      {"(1 + 2)*3", 9.0},
      {"8 - 3 - 2", 3.0},
      {"8 / 4 / 2", 1.0},
      {"2 * -3", -6.0},
      {"--2", 2.0},
      {"+2 - +1", 1.0},
      {"-(1 - 4) * 2", 6.0},
      {"sqrt(16)", 4.0},
      {"L1 / L2 * k", 0.3 / 0.2 * 2.5},
      {"-L3b*cos(alpha3) + L3c*sin(alpha3)", -0.12 * std::cos(1.1) + 0.07 * std::sin(1.1)},
      {"L1*cos(alpha) - L2*sin(beta)", 0.3 * std::cos(0.5) - 0.2 * std::sin(-0.25)},
      {"tan(alpha - beta) * L2", std::tan(0.75) * 0.2},
      {"sqrt(k*k + 1) * (L1 - L2)", std::sqrt(7.25) * 0.1},
      {"L1 / (L2 + L3b) * alpha", 0.3 / 0.32 * 0.5},
      {"0 + L1", 0.3},
      {" \tL1\n ", 0.3},
  };
  for (const Case& c : cases) {
    EXPECT_NEAR(Parse(c.text).Evaluate(p), c.expected, kValueTolerance) << c.text;
  }
}

TEST(Expression, ParsesDecimalNumberForms) {
  const VectorX p;
  EXPECT_EQ(Parse("1").Evaluate(p), 1.0);
  EXPECT_EQ(Parse("1.5").Evaluate(p), 1.5);
  EXPECT_EQ(Parse(".5").Evaluate(p), 0.5);
  EXPECT_EQ(Parse("1.").Evaluate(p), 1.0);
  EXPECT_EQ(Parse("1e-3").Evaluate(p), 1e-3);
  EXPECT_EQ(Parse("2.5E+2").Evaluate(p), 250.0);
  EXPECT_EQ(Parse("0.0").dimension(), Dimension::kAny);
  EXPECT_EQ(Parse("-0").dimension(), Dimension::kAny);
}

TEST(Expression, KeepsTextAndListsSortedUniqueDependencies) {
  const Expression e = Parse("L2*cos(alpha) + L1*sin(alpha) - L2");
  EXPECT_EQ(e.text(), "L2*cos(alpha) + L1*sin(alpha) - L2");
  EXPECT_EQ(e.dependencies(), (std::vector<int>{0, 1, 2}));
  EXPECT_TRUE(Parse("3 * 4").dependencies().empty());
}

TEST(Expression, GradientMatchesCentralDifferences) {
  const char* const texts[] = {
      "-L3b*cos(alpha3) + L3c*sin(alpha3)",
      "L1*cos(alpha) - L2*sin(beta)",
      "tan(alpha - beta) * L2",
      "sqrt(k*k + 1) * (L1 - L2)",
      "L1 / (L2 + L3b) * alpha",
      "-(L1 - L2) / (k * L3c) * L3b",
      "k*k*L1 + sin(alpha)*sin(alpha)*L2",
      "L1",
      "-alpha3",
  };
  std::mt19937_64 rng = MakeRng();
  std::uniform_real_distribution<double> scale(0.5, 1.5);
  for (int trial = 0; trial < 5; ++trial) {
    // Random non-zero state around the nominal mechanism (keeps sqrt and / well defined).
    VectorX p = NominalParameters();
    for (int i = 0; i < p.size(); ++i) p[i] *= scale(rng);
    for (const char* text : texts) {
      const Expression e = Parse(text);
      const std::vector<int>& deps = e.dependencies();
      const int n = static_cast<int>(deps.size());
      VectorX x(n);
      for (int k = 0; k < n; ++k) x[k] = p[deps[k]];
      MatrixX analytic(1, n);
      const double value = e.Evaluate(p, analytic.data());
      EXPECT_EQ(value, e.Evaluate(p)) << text;
      const testing::VectorFunction f = [&](const VectorX& y) {
        VectorX q = p;
        for (int k = 0; k < n; ++k) q[deps[k]] = y[k];
        return VectorX::Constant(1, e.Evaluate(q));
      };
      EXPECT_TRUE(testing::JacobianMatches(
          f, x, analytic, {kGradientRelativeTolerance, kGradientAbsoluteTolerance}))
          << text << " (seed " << Seed() << ", trial " << trial << ")";
    }
  }
}

TEST(Expression, GradientOfAConstantIsEmpty) {
  EXPECT_EQ(Parse("2 * 3").Evaluate(VectorX(), nullptr), 6.0);
}

TEST(Expression, AcceptsEachDimensionRule) {
  struct Case {
    const char* text;
    Dimension expected;
  };
  const Case cases[] = {
      {"2", Dimension::kNumber},
      {"0", Dimension::kAny},
      {"L1", Dimension::kLength},
      {"L1 + L2", Dimension::kLength},
      {"L1 - L2", Dimension::kLength},
      {"alpha + beta", Dimension::kAngle},
      {"k + 1", Dimension::kNumber},
      {"L1 + 0", Dimension::kLength},
      {"0 - alpha", Dimension::kAngle},
      {"0 + 0", Dimension::kAny},
      {"2 * L1", Dimension::kLength},
      {"L1 * k", Dimension::kLength},
      {"k * alpha", Dimension::kAngle},
      {"0 * L1", Dimension::kLength},
      {"L1 / 2", Dimension::kLength},
      {"alpha / k", Dimension::kAngle},
      {"L1 / L2", Dimension::kNumber},
      {"alpha / beta", Dimension::kNumber},
      {"0 / L1", Dimension::kNumber},
      {"sin(alpha)", Dimension::kNumber},
      {"cos(alpha)", Dimension::kNumber},
      {"tan(alpha)", Dimension::kNumber},
      {"cos(0)", Dimension::kNumber},
      {"sqrt(k)", Dimension::kNumber},
      {"sqrt(L1 / L2)", Dimension::kNumber},
      {"-L1", Dimension::kLength},
      {"-alpha", Dimension::kAngle},
      {"+L1", Dimension::kLength},
      {"L1 * cos(alpha) + L2 * sin(beta)", Dimension::kLength},
  };
  for (const Case& c : cases) {
    EXPECT_EQ(Parse(c.text).dimension(), c.expected) << c.text;
  }
}

TEST(Expression, RejectsEachDimensionRule) {
  struct Case {
    const char* text;
    const char* problem;
  };
  const Case cases[] = {
      {"L1 + 5", "cannot add length and number (give lengths as parameters, not literals)"},
      {"5 + L1", "cannot add number and length (give lengths as parameters, not literals)"},
      {"alpha + 1", "cannot add angle and number (give angles as parameters, not literals)"},
      {"L1 + alpha", "cannot add length and angle"},
      {"L1 - 5", "cannot subtract number from length"},
      {"alpha - L1", "cannot subtract length from angle"},
      {"L1 * L2", "cannot multiply length by length"},
      {"alpha * beta", "cannot multiply angle by angle"},
      {"L1 * alpha", "cannot multiply length by angle"},
      {"alpha * L1", "cannot multiply angle by length"},
      {"2 / L1", "cannot divide number by length"},
      {"1 / alpha", "cannot divide number by angle"},
      {"L1 / alpha", "cannot divide length by angle"},
      {"L1 / 0", "division by the literal 0"},
      {"sin(L1)", "sin needs an angle, got length"},
      {"cos(k)", "cos needs an angle, got number"},
      {"tan(1)", "tan needs an angle, got number"},
      {"sqrt(L1)", "sqrt needs a number, got length"},
      {"sqrt(alpha)", "sqrt needs a number, got angle"},
      {"-L1 + 1", "cannot add length and number"},
  };
  for (const Case& c : cases) {
    EXPECT_NE(ParseError(c.text).find(c.problem), std::string::npos)
        << c.text << " -> " << ParseError(c.text);
  }
}

TEST(Expression, ErrorMessageGivesLocationTextAndProblem) {
  EXPECT_EQ(ParseError("-L3b*cos(alpha3) + 5"),
            "arm.yaml:12:9: expression '-L3b*cos(alpha3) + 5': cannot add length and number "
            "(give lengths as parameters, not literals)");
}

TEST(Expression, RejectsUnknownParameter) {
  EXPECT_EQ(ParseError("L3x + 1"), "arm.yaml:12:9: expression 'L3x + 1': unknown parameter 'L3x'");
  EXPECT_NE(ParseError("L1", ParameterLookup()).find("unknown parameter 'L1'"), std::string::npos);
}

TEST(Expression, RejectsUnknownFunction) {
  const std::string message = ParseError("exp(k)");
  EXPECT_NE(message.find("arm.yaml:12:9: expression 'exp(k)': unknown function 'exp'"),
            std::string::npos)
      << message;
}

TEST(Expression, SyntaxErrorsNameTheColumn) {
  struct Case {
    const char* text;
    const char* problem;
  };
  const Case cases[] = {
      {"L1 +", "expected a number, parameter or '(' at column 5"},
      {"L1 * * L2", "expected a number, parameter or '(' at column 6"},
      {"(L1 + L2", "expected ')' at column 9"},
      {"cos(alpha", "expected ')' at column 10"},
      {"L1 + #", "expected a number, parameter or '(' at column 6"},
      {"1e+", "malformed exponent in number at column 1"},
      {"2 * .", "malformed number at column 5"},
      {"1e999", "number '1e999' out of range at column 1"},
  };
  for (const Case& c : cases) {
    const std::string message = ParseError(c.text);
    EXPECT_NE(message.find(std::string("arm.yaml:12:9: expression '") + c.text + "': " + c.problem),
              std::string::npos)
        << c.text << " -> " << message;
  }
  EXPECT_EQ(ParseError("L1 +"),
            "arm.yaml:12:9: expression 'L1 +': expected a number, parameter or '(' at column 5");
}

TEST(Expression, RejectsTrailingGarbage) {
  EXPECT_NE(ParseError("L1 L2").find("unexpected 'L' at column 4"), std::string::npos);
  EXPECT_NE(ParseError("L1)").find("unexpected ')' at column 3"), std::string::npos);
  EXPECT_NE(ParseError("2L1").find("unexpected 'L' at column 2"), std::string::npos);
  EXPECT_NE(ParseError("1.5.2").find("unexpected '.' at column 4"), std::string::npos);
}

TEST(Expression, RejectsEmptyText) {
  EXPECT_EQ(ParseError(""), "arm.yaml:12:9: expression '': empty expression");
  EXPECT_NE(ParseError("  \t").find("empty expression"), std::string::npos);
}

TEST(Expression, RejectsNestingDeeperThanTheLimit) {
  const int limit = Expression::kMaxDepth;
  const std::string ok = std::string(limit, '(') + "L1" + std::string(limit, ')');
  EXPECT_EQ(Parse(ok).Evaluate(NominalParameters()), 0.3);
  const std::string deep = std::string(limit + 1, '(') + "L1" + std::string(limit + 1, ')');
  EXPECT_NE(ParseError(deep).find("nested deeper than 64"), std::string::npos);
  EXPECT_NE(ParseError(std::string(limit + 1, '-') + "1").find("nested deeper than 64"),
            std::string::npos);
}

TEST(Expression, RejectsTooManyDependencies) {
  const ParameterLookup numbered = [](std::string_view name) -> std::optional<ParameterInfo> {
    if (name.size() < 2 || name[0] != 'p') return std::nullopt;
    return ParameterInfo{std::stoi(std::string(name.substr(1))), Dimension::kLength};
  };
  std::string text = "p0";
  for (int i = 1; i < Expression::kMaxDependencies; ++i) text += " + p" + std::to_string(i);
  const Expression e = Expression::Parse(text, numbered, kWhere);
  EXPECT_EQ(e.dependencies().size(), static_cast<std::size_t>(Expression::kMaxDependencies));
  VectorX p = VectorX::Ones(Expression::kMaxDependencies);
  std::vector<double> gradient(Expression::kMaxDependencies);
  EXPECT_EQ(e.Evaluate(p, gradient.data()), Expression::kMaxDependencies);
  EXPECT_EQ(gradient, std::vector<double>(Expression::kMaxDependencies, 1.0));

  text += " + p" + std::to_string(Expression::kMaxDependencies);
  EXPECT_NE(ParseError(text, numbered).find("reads 17 parameters, at most 16 allowed"),
            std::string::npos);
}

TEST(Expression, EvaluateDoesNotAllocate) {
  const VectorX p = NominalParameters();
  const Expression e =
      Parse("-L3b*cos(alpha3) + L3c*sin(alpha3) + sqrt(k) * L1 / (L2 + L3b) * L3c");
  std::vector<double> gradient(e.dependencies().size());
  double sum = 0.0;
  const long before = g_allocation_count;
#ifdef PRIMER_CHECK_MALLOC
  Eigen::internal::set_is_malloc_allowed(false);
#endif
  for (int i = 0; i < 100; ++i) {
    sum += e.Evaluate(p);
    sum += e.Evaluate(p, gradient.data());
  }
#ifdef PRIMER_CHECK_MALLOC
  Eigen::internal::set_is_malloc_allowed(true);
#endif
  EXPECT_EQ(g_allocation_count, before);
  EXPECT_TRUE(std::isfinite(sum));
}

TEST(Expression, CopiesEvaluateLikeTheOriginal) {
  const VectorX p = NominalParameters();
  const Expression original = Parse("L1*cos(alpha) - L2");
  Expression copy = original;
  EXPECT_EQ(copy.Evaluate(p), original.Evaluate(p));
  EXPECT_EQ(copy.text(), original.text());
  copy = Expression::Constant(2.0);
  EXPECT_EQ(copy.Evaluate(p), 2.0);
  EXPECT_EQ(original.dependencies(), (std::vector<int>{0, 1, 2}));
}

}  // namespace
}  // namespace primer::linkage

// The one NAME=VALUE parser (common/assignment.h).
#include "common/assignment.h"

#include <gtest/gtest.h>

#include "common/error.h"

namespace primer {
namespace {

const AssignmentForm kForm{"--left-primer", "SITE=MM", "L3b=10.5",
                           "a finite number of millimetres"};

std::string ErrorOf(const std::vector<std::string>& texts) {
  try {
    ParseAssignments(texts, kForm);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(ParseAssignment, DecimalAndExponentNumbers) {
  EXPECT_EQ(ParseAssignment("L3b=10.5", kForm).value, 10.5);
  EXPECT_EQ(ParseAssignment("L3b=-1e1", kForm).value, -10.0);
  EXPECT_EQ(ParseAssignment("L3b=+2", kForm).name, "L3b");
  // The first '=' separates: the rest is the value.
  EXPECT_NE(ErrorOf({"a=1=2"}).find("'1=2' is not a finite number"), std::string::npos);
}

TEST(ParseAssignment, HexInfNanAndJunkAreRejectedNamingTheOption) {
  for (const char* bad : {"L3b=0x10", "L3b=0X1p4", "L3b=inf", "L3b=nan", "L3b=1e999",
                          "L3b=", "L3b= 1", "L3b=1mm", "L3b=ten"}) {
    const std::string e = ErrorOf({bad});
    EXPECT_NE(e.find(std::string("--left-primer '") + bad + "'"), std::string::npos) << e;
    EXPECT_NE(e.find("is not a finite number of millimetres"), std::string::npos) << e;
  }
  EXPECT_NE(ErrorOf({"L3b"}).find("expected SITE=MM, e.g. L3b=10.5"), std::string::npos);
  EXPECT_NE(ErrorOf({"=3"}).find("expected SITE=MM"), std::string::npos);
}

TEST(ParseAssignment, ANameGivenTwiceIsAnError) {
  const std::string e = ErrorOf({"L3b=1", "L5a=2", "L3b=3"});
  EXPECT_NE(e.find("--left-primer sets 'L3b' twice ('L3b=1' and 'L3b=3')"), std::string::npos) << e;
  EXPECT_EQ(ErrorOf({"L3b=1", "L5a=2"}), "");
}

TEST(ParseAssignment, ALongSettingIsNotEchoedWhole) {
  const std::string e = ErrorOf({"L3b=" + std::string(10000, '9') + "x"});
  EXPECT_LT(e.size(), 400u) << e;
}

}  // namespace
}  // namespace primer

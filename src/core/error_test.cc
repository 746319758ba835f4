#include "skysweep/core/error.h"

#include <gtest/gtest.h>

#include "skysweep/core/logging.h"

namespace skysweep {
namespace {

int Checked(int x) {
  SKYSWEEP_CHECK(x > 0) << "x was " << x;
  return x;
}

int Required(int x) {
  SKYSWEEP_REQUIRE(x > 0) << "images.txt:12: width " << x << " must be positive";
  return x;
}

TEST(ErrorTest, CheckThrowsInternalErrorWithLocation) {
  EXPECT_EQ(Checked(3), 3);
  try {
    Checked(-1);
    FAIL();
  } catch (const InternalError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("x > 0"), std::string::npos) << msg;
    EXPECT_NE(msg.find("error_test.cc"), std::string::npos) << msg;
    EXPECT_NE(msg.find("x was -1"), std::string::npos) << msg;
  }
}

TEST(ErrorTest, RequireThrowsPlainInputError) {
  EXPECT_EQ(Required(1), 1);
  try {
    Required(0);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "images.txt:12: width 0 must be positive");
  }
}

TEST(LoggingTest, LevelsAndSink) {
  std::vector<std::pair<LogLevel, std::string>> lines;
  SetLogSink([&](LogLevel l, const std::string& s) { lines.emplace_back(l, s); });
  const LogLevel old = GetLogLevel();
  SetLogLevel(LogLevel::kWarning);
  int evaluated = 0;
  SKYSWEEP_LOG(kInfo) << "hidden " << ++evaluated;
  SKYSWEEP_LOG(kWarning) << "shown " << 7;
  SetLogLevel(old);
  SetLogSink(nullptr);
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_EQ(lines[0].second, "shown 7");
  EXPECT_EQ(evaluated, 0);  // disabled messages are not evaluated
  EXPECT_EQ(LogLevelFromString("debug"), LogLevel::kDebug);
  EXPECT_THROW(LogLevelFromString("loud"), InputError);
}

}  // namespace
}  // namespace skysweep

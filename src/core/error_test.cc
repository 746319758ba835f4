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
    EXPECT_EQ(e.field(), "");
    EXPECT_EQ(e.detail(), "images.txt:12: width 0 must be positive");
  }
}

int RequiredField(int views) {
  SKYSWEEP_REQUIRE_FIELD(views == 4, "views") << "must name 4 images, got " << views;
  return views;
}

TEST(ErrorTest, InputErrorCarriesTheField) {
  const InputError e("scale", "= 2 must be in (0, 1]");
  EXPECT_STREQ(e.what(), "scale = 2 must be in (0, 1]");
  EXPECT_EQ(e.field(), "scale");
  EXPECT_EQ(e.detail(), "= 2 must be in (0, 1]");
  const InputError copy = e;  // what() owns the field: a copy keeps both parts
  EXPECT_EQ(copy.field(), "scale");
  EXPECT_EQ(copy.detail(), "= 2 must be in (0, 1]");
  const InputError unnamed("", "a detail");
  EXPECT_STREQ(unnamed.what(), "a detail");
  EXPECT_EQ(unnamed.field(), "");
  EXPECT_EQ(unnamed.detail(), "a detail");
}

TEST(ErrorTest, RequireFieldThrowsInputErrorWithTheField) {
  EXPECT_EQ(RequiredField(4), 4);
  try {
    RequiredField(3);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "views");
    EXPECT_EQ(e.detail(), "must name 4 images, got 3");
    EXPECT_STREQ(e.what(), "views must name 4 images, got 3");
  }
}

FieldError ValidateScale(double scale) {
  if (!(scale > 0 && scale <= 1))
    return InvalidField("scale") << "= " << scale << " must be in (0, 1]";
  return {};
}

TEST(ErrorTest, FieldErrorPrefixesNestedFieldsAndThrows) {
  EXPECT_TRUE(ValidateScale(0.5).empty());
  EXPECT_TRUE(ValidateScale(0.5).Prefixed("depth").empty());
  EXPECT_NO_THROW(ThrowIfInvalid(ValidateScale(0.5)));
  const FieldError e = ValidateScale(2);
  EXPECT_FALSE(e.empty());
  EXPECT_EQ(e.field, "scale");
  EXPECT_EQ(e.detail, "= 2 must be in (0, 1]");
  EXPECT_EQ(e.message(), "scale = 2 must be in (0, 1]");
  const FieldError nested = e.Prefixed("change").Prefixed("jobs[1]");
  EXPECT_EQ(nested.field, "jobs[1].change.scale");
  EXPECT_EQ(nested.detail, e.detail);
  EXPECT_EQ((FieldError{"", "needs a name"}.Prefixed("town").field), "town");
  try {
    ThrowIfInvalid(nested);
    FAIL();
  } catch (const InputError& error) {
    EXPECT_EQ(error.field(), "jobs[1].change.scale");
    EXPECT_STREQ(error.what(), "jobs[1].change.scale = 2 must be in (0, 1]");
  }
  try {
    ThrowIfInvalid(e, "config.json");
    FAIL();
  } catch (const InputError& error) {
    EXPECT_EQ(error.field(), "scale");
    EXPECT_EQ(error.detail(), "= 2 must be in (0, 1] (in config.json)");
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

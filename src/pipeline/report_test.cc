#include "skysweep/pipeline/report.h"

#include <gtest/gtest.h>

namespace skysweep {
namespace {

TEST(ReportTest, Base64KnownVectors) {
  EXPECT_EQ(Base64Encode(""), "");
  EXPECT_EQ(Base64Encode("f"), "Zg==");
  EXPECT_EQ(Base64Encode("fo"), "Zm8=");
  EXPECT_EQ(Base64Encode("foo"), "Zm9v");
  EXPECT_EQ(Base64Encode("foobar"), "Zm9vYmFy");
}

TEST(ReportTest, EmbedsImagesAndEscapesText) {
  ReportFrame f;
  f.name = "000002.png <ref>";
  f.detections = ImageU8(32, 16, 3);
  f.selective_depth = ImageU8(32, 16, 3);
  f.facts = {{"RoIs", "3"}};
  const std::string html = RenderHtmlReport({f}, {{"key-frames", "1"}});
  EXPECT_NE(html.find("data:image/png;base64,iVBORw0KGgo"), std::string::npos);  // PNG magic
  EXPECT_NE(html.find("000002.png &lt;ref&gt;"), std::string::npos);
  EXPECT_NE(html.find("not computed"), std::string::npos);  // no full depth given
  EXPECT_EQ(html.find("<ref>"), std::string::npos);
}

}  // namespace
}  // namespace skysweep

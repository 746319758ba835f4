#include "skysweep/pipeline/report.h"

#include <gtest/gtest.h>

namespace skysweep {
namespace {

TEST(ReportTest, LinksThumbnailsAndEscapesText) {
  ReportFrame f;
  f.name = "000002.png <ref>";
  f.detections = {"000002/thumb_detections.jpg", "000002/detections.png"};
  f.selective_depth = {"000002/thumb_depth.jpg", ""};  // depth.png not written: no link
  f.min_depth = 20;
  f.max_depth = 60;
  f.stage_ms = {{"detect", 40}, {"depth.sgm", 120}, {"write", 10}};
  f.facts = {{"RoIs", "3"}};
  ReportOptions o;
  o.depth_colors = {{255, 0, 0}, {0, 0, 255}};
  const std::string html = RenderHtmlReport({f}, {{"key-frames", "1"}}, o);
  EXPECT_EQ(html.find("data:image"), std::string::npos);  // no image data in the page
  EXPECT_NE(html.find("<a href=\"000002/detections.png\"><img loading=lazy "
                      "src=\"000002/thumb_detections.jpg\"></a>"),
            std::string::npos);
  EXPECT_NE(html.find("<img loading=lazy src=\"000002/thumb_depth.jpg\"></figure>"),
            std::string::npos);
  EXPECT_NE(html.find("000002.png &lt;ref&gt;"), std::string::npos);
  EXPECT_EQ(html.find("full-image depth"), std::string::npos);  // no key-frame has one
  ReportFrame other = f;
  other.full_depth = {"000003/thumb_depth_full.jpg", "000003/depth_full.png"};
  const std::string two = RenderHtmlReport({f, other}, {}, o);
  EXPECT_NE(two.find("not computed"), std::string::npos);  // the first has no full depth
  EXPECT_EQ(html.find("<ref>"), std::string::npos);
  // Colour bar in metres: the ends and quarters of the key-frame's range.
  EXPECT_NE(html.find("rgb(255,0,0) 0.0%,rgb(0,0,255) 100.0%"), std::string::npos);
  EXPECT_NE(html.find("<span>20.0</span><span>30.0</span><span>40.0</span><span>50.0</span>"
                      "<span>60.0 m</span>"),
            std::string::npos);
  // The stage chart: one bar segment per stage, the longest key-frame spans the axis (1000 px).
  EXPECT_NE(html.find("<svg class=chart"), std::string::npos);
  EXPECT_NE(html.find("width=\"705.88\""), std::string::npos);  // 120 of 170 ms
  EXPECT_NE(html.find("<title>000002.png &lt;ref&gt; depth.sgm: 120.0 ms</title>"),
            std::string::npos);
}

}  // namespace
}  // namespace skysweep

#include "frame_feed.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "skysweep/core/logging.h"
#include "skysweep/core/timer.h"

namespace skysweep::pipeline {
namespace {

namespace fs = std::filesystem;

TEST(FrameFeedTest, SequenceAndStream) {
  auto seq = MakeSequenceFeed({"a.png", "b.png"});
  EXPECT_EQ(seq->Next(nullptr), "a.png");
  EXPECT_EQ(seq->Next(nullptr), "b.png");
  EXPECT_FALSE(seq->Next(nullptr).has_value());

  std::istringstream in("000001.png\n\n# comment\n  000002.png \r\n");
  auto stream = MakeStreamFeed(in);
  EXPECT_EQ(stream->Next(nullptr), "000001.png");
  EXPECT_EQ(stream->Next(nullptr), "000002.png");
  EXPECT_FALSE(stream->Next(nullptr).has_value());

  std::atomic<bool> stop{true};
  auto stopped = MakeSequenceFeed({"a.png"});
  EXPECT_FALSE(stopped->Next(&stop).has_value());
}

TEST(FrameFeedTest, DirectoryEmitsNewFilesInOrderAndTimesOut) {
  const fs::path dir = fs::temp_directory_path() / ("skysweep_feed_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  auto touch = [&](const std::string& name) { std::ofstream(dir / name) << "data"; };
  touch("000002.png");
  touch("000001.png");
  touch("notes.txt");  // not an image
  auto feed = MakeDirectoryFeed(dir.string(), {.poll_s = 0.01, .idle_timeout_s = 0.3});
  EXPECT_EQ(feed->Next(nullptr), "000001.png");
  EXPECT_EQ(feed->Next(nullptr), "000002.png");
  std::thread late([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(60));
    touch("000003.png");
  });
  EXPECT_EQ(feed->Next(nullptr), "000003.png");
  late.join();
  touch("000000.png");                            // sorts before the last emitted one: ignored
  EXPECT_FALSE(feed->Next(nullptr).has_value());  // idle timeout
  fs::remove_all(dir);
}

TEST(FrameFeedTest, DirectoryReportsRewrittenAndLateFilesOnce) {
  const fs::path dir =
      fs::temp_directory_path() / ("skysweep_feed_late_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::vector<std::string> warnings;
  SetLogSink([&](LogLevel level, const std::string& line) {
    if (level == LogLevel::kWarning) warnings.push_back(line);
  });
  std::ofstream(dir / "000001.png") << "data";
  std::ofstream(dir / "000002.png") << "data";
  auto feed = MakeDirectoryFeed(dir.string(), {.poll_s = 0.01, .idle_timeout_s = 0.2});
  EXPECT_EQ(feed->Next(nullptr), "000001.png");
  EXPECT_EQ(feed->Next(nullptr), "000002.png");
  EXPECT_TRUE(warnings.empty());
  std::ofstream(dir / "000001.png", std::ios::trunc) << "rewritten";  // arrives a second time
  std::ofstream(dir / "000000.png") << "late";
  EXPECT_FALSE(feed->Next(nullptr).has_value());  // polls many times until the idle timeout
  SetLogSink(nullptr);
  std::sort(warnings.begin(), warnings.end());  // directory listing order is unspecified
  ASSERT_EQ(warnings.size(), 2u);
  EXPECT_NE(warnings[0].find("000000.png arrived after later frames"), std::string::npos)
      << warnings[0];
  EXPECT_NE(warnings[1].find("000001.png was rewritten after it was taken"), std::string::npos)
      << warnings[1];
  fs::remove_all(dir);
}

// A run that falls behind skips the oldest waiting frames, reporting each, and keeps at most
// max_backlog frames of delay; without max_backlog every frame is taken.
TEST(FrameFeedTest, DirectorySkipsTheBacklogBeyondMaxBacklog) {
  const fs::path dir =
      fs::temp_directory_path() / ("skysweep_feed_backlog_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  for (int i = 0; i < 10; ++i) std::ofstream(dir / ("00000" + std::to_string(i) + ".png")) << "d";
  std::vector<std::string> skipped;
  DirectoryFeedOptions o{.poll_s = 0.01, .idle_timeout_s = 0.1, .max_backlog = 3};
  o.on_skip = [&](const std::string& name, const std::string& reason) {
    skipped.push_back(name);
    EXPECT_NE(reason.find("9 frames were waiting, more than max_backlog 3"), std::string::npos)
        << reason;
  };
  auto feed = MakeDirectoryFeed(dir.string(), o);
  // Nine finished frames wait (the newest may still be written): six are skipped.
  EXPECT_EQ(feed->Next(nullptr), "000006.png");
  EXPECT_EQ(skipped, (std::vector<std::string>{"000000.png", "000001.png", "000002.png",
                                               "000003.png", "000004.png", "000005.png"}));
  EXPECT_EQ(feed->Next(nullptr), "000007.png");
  EXPECT_EQ(feed->Next(nullptr), "000008.png");
  EXPECT_EQ(feed->Next(nullptr), "000009.png");
  EXPECT_FALSE(feed->Next(nullptr).has_value());
  EXPECT_EQ(skipped.size(), 6u);
  // Every frame without a limit, the earlier ones at once (later ones exist).
  auto all = MakeDirectoryFeed(dir.string(), {.poll_s = 2.0, .idle_timeout_s = 0.1});
  Timer t;
  for (int i = 0; i < 9; ++i) EXPECT_EQ(all->Next(nullptr), "00000" + std::to_string(i) + ".png");
  EXPECT_LT(t.ElapsedSeconds(), 2.0);           // no poll interval waited
  EXPECT_EQ(all->Next(nullptr), "000009.png");  // the newest after a second poll
  fs::remove_all(dir);
}

}  // namespace
}  // namespace skysweep::pipeline

#include "frame_feed.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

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
  auto feed = MakeDirectoryFeed(dir.string(), 0.01, 0.3);
  EXPECT_EQ(feed->Next(nullptr), "000001.png");
  EXPECT_EQ(feed->Next(nullptr), "000002.png");
  std::thread late([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(60));
    touch("000003.png");
  });
  EXPECT_EQ(feed->Next(nullptr), "000003.png");
  late.join();
  touch("000000.png");  // sorts before the last emitted one: ignored
  EXPECT_FALSE(feed->Next(nullptr).has_value());  // idle timeout
  fs::remove_all(dir);
}

}  // namespace
}  // namespace skysweep::pipeline

// Corrupted model files: seeded mutations of the shipped model (truncations, bit flips and byte
// overwrites in the zip directory, the local headers, data.pkl, config_json and tensor data; half
// of the record-byte mutations with their CRC-32 rewritten, so that the checks behind the CRC see
// them) and rebuilt archives with wrong tensors or a config that disagrees with the weights. Every
// load either succeeds (and the detector then runs) or throws an InputError of one printable line
// that names the file; none crashes, hangs or allocates gigabytes. SKYSWEEP_MODEL_MUTATIONS sets
// the number of random mutations (default 120), SKYSWEEP_MODEL_MUTATION_SEED the seed (default 1);
// SKYSWEEP_MODEL_MUTATION_VERBOSE=1 prints each load's outcome.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <torch/torch.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include "model_archive.h"
#include "skysweep/core/error.h"
#include "skysweep/detect/detector.h"

namespace skysweep::detect {
namespace {
namespace fs = std::filesystem;
using Bytes = std::string;

const char* const kShippedModel = SKYSWEEP_SOURCE_DIR "/models/building_mobilenetv3.skym";
// A hang guard, not a speed test: a load of the shipped model takes a fraction of a second.
constexpr double kMaxLoadSeconds = 20.0;
// Peak memory growth allowed over the whole test (the model is ~10 MB; a load holds ~3 copies).
constexpr long kMaxRssGrowthKiB = 1L << 20;

int EnvInt(const char* name, int fallback) {
  const char* v = std::getenv(name);
  return v != nullptr && *v != '\0' ? std::atoi(v) : fallback;
}

long PeakRssKiB() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss;
}

std::uint32_t Le32(const Bytes& b, std::size_t at) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i)
    v |= static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + i])) << (8 * i);
  return v;
}
std::uint16_t Le16(const Bytes& b, std::size_t at) {
  return static_cast<std::uint16_t>(static_cast<unsigned char>(b[at]) |
                                    static_cast<unsigned char>(b[at + 1]) << 8);
}
void PutLe32(Bytes* b, std::size_t at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) (*b)[at + i] = static_cast<char>((v >> (8 * i)) & 0xff);
}

// Where the parts of a stored (uncompressed) zip archive lie: [begin, end) byte ranges.
struct Range {
  std::size_t begin = 0, end = 0;
  std::size_t size() const { return end - begin; }
};
struct ZipEntry {
  std::string name;
  Range local_header, payload, central_record;
};
struct ZipLayout {
  std::vector<ZipEntry> entries;
  Range central_directory;  // central records + end record
  Range pickle;             // data.pkl's payload
  Range config;             // the config_json text inside data.pkl
  std::vector<Range> tensors;
};

ZipLayout ParseZip(const Bytes& b) {
  ZipLayout z;
  const std::size_t eocd = b.size() - 22;
  EXPECT_EQ(Le32(b, eocd), 0x06054b50u) << "end of central directory (no zip comment expected)";
  const std::size_t count = Le16(b, eocd + 10);
  std::size_t at = Le32(b, eocd + 16);
  z.central_directory = {at, b.size()};
  for (std::size_t i = 0; i < count; ++i) {
    EXPECT_EQ(Le32(b, at), 0x02014b50u);
    ZipEntry e;
    const std::size_t name_len = Le16(b, at + 28), extra = Le16(b, at + 30),
                      comment = Le16(b, at + 32);
    e.name = b.substr(at + 46, name_len);
    e.central_record = {at, at + 46 + name_len + extra + comment};
    const std::size_t local = Le32(b, at + 42);
    const std::size_t local_name = Le16(b, local + 26), local_extra = Le16(b, local + 28);
    e.local_header = {local, local + 30 + local_name};
    e.payload.begin = local + 30 + local_name + local_extra;
    e.payload.end = e.payload.begin + Le32(b, at + 20);
    at = e.central_record.end;
    if (e.name.size() >= 8 && e.name.compare(e.name.size() - 8, 8, "data.pkl") == 0)
      z.pickle = e.payload;
    if (e.name.find("/data/") != std::string::npos) z.tensors.push_back(e.payload);
    z.entries.push_back(std::move(e));
  }
  // "config_json", its memo put, then BINUNICODE 'X' + 4-byte length + the text.
  const std::size_t key = b.find("config_json", z.pickle.begin);
  const std::size_t text_op = b.find('X', key + 11);
  z.config.begin = text_op + 5;
  z.config.end = z.config.begin + Le32(b, text_op + 1);
  return z;
}

// Rewrites every record's CRC-32 in the central directory from its (mutated) bytes: a file as a
// faulty writer, or someone who edits a model on purpose, makes it. `b` has `z`'s layout.
void RecomputeCrcs(Bytes* b, const ZipLayout& z) {
  for (const ZipEntry& e : z.entries) {
    const auto crc =
        crc32_z(crc32_z(0, nullptr, 0), reinterpret_cast<const Bytef*>(b->data() + e.payload.begin),
                e.payload.size());
    PutLe32(b, e.central_record.begin + 16, static_cast<std::uint32_t>(crc));
  }
}

struct Mutation {
  Bytes bytes;
  std::string what;
};

std::string Where(const ZipLayout& z, std::size_t at) {
  if (at >= z.config.begin && at < z.config.end) return "config_json";
  if (at >= z.pickle.begin && at < z.pickle.end) return "data.pkl";
  if (at >= z.central_directory.begin) return "central directory";
  for (const ZipEntry& e : z.entries) {
    if (at >= e.local_header.begin && at < e.payload.begin) return "local header of " + e.name;
    if (at >= e.payload.begin && at < e.payload.end) return e.name;
  }
  return "between records";
}

// Mutation i of a seeded series: the kind cycles with i, the place and value come from the seed.
Mutation Mutate(const Bytes& base, const ZipLayout& z, int i, unsigned seed) {
  std::mt19937_64 rng(seed * 1000003u + static_cast<unsigned>(i));
  const auto pick = [&](std::size_t begin, std::size_t end) {
    return std::uniform_int_distribution<std::size_t>(begin, end - 1)(rng);
  };
  const auto pick_in = [&](const Range& r) { return pick(r.begin, r.end); };
  const auto byte = [&] { return static_cast<char>(pick(0, 256)); };
  Mutation m{base, ""};
  const auto flip = [&](std::size_t at) {
    const int bit = static_cast<int>(pick(0, 8));
    m.bytes[at] = static_cast<char>(m.bytes[at] ^ (1 << bit));
    m.what = "flip bit " + std::to_string(bit) + " of byte " + std::to_string(at) + " (" +
             Where(z, at) + ")";
  };
  const auto overwrite = [&](std::size_t at) {
    m.bytes[at] = byte();
    m.what = "overwrite byte " + std::to_string(at) + " (" + Where(z, at) + ")";
  };
  bool payload_only = false;  // the mutation changed record bytes only
  const ZipEntry& entry = z.entries[pick(0, z.entries.size())];
  const Range& tensor = z.tensors[pick(0, z.tensors.size())];
  constexpr int kKinds = 14;
  switch (i % kKinds) {
    case 0: {
      const std::size_t n = pick(0, base.size());
      m.bytes.resize(n);
      m.what = "truncate to " + std::to_string(n) + " bytes";
      break;
    }
    case 1: {  // inside the central directory, where most truncations of a download end
      const std::size_t n = pick(z.central_directory.begin, base.size());
      m.bytes.resize(n);
      m.what = "truncate to " + std::to_string(n) + " bytes (central directory)";
      break;
    }
    case 2:
      flip(pick(0, base.size()));
      break;
    case 3:
      flip(pick_in(z.central_directory));
      break;
    case 4:
      overwrite(pick_in(z.central_directory));
      break;
    case 5:
      flip(pick_in(entry.local_header));
      break;
    case 6:
      flip(pick_in(z.pickle));
      payload_only = true;
      break;
    case 7:
      overwrite(pick_in(z.pickle));
      payload_only = true;
      break;
    case 8:
      overwrite(pick_in(z.config));
      payload_only = true;
      break;
    case 9:
      flip(pick_in(tensor));
      payload_only = true;
      break;
    case 10:
      flip(pick_in(entry.central_record));
      break;
    case 11: {  // a run of zeros, as a bad sector or an interrupted copy leaves
      const std::size_t at = pick(0, base.size());
      const std::size_t n = std::min(pick(1, 4097), base.size() - at);
      std::fill_n(m.bytes.begin() + static_cast<std::ptrdiff_t>(at), n, '\0');
      m.what = "zero " + std::to_string(n) + " bytes at " + std::to_string(at) + " (" +
               Where(z, at) + ")";
      break;
    }
    case 12: {  // random bytes over a run inside data.pkl
      const std::size_t at = pick_in(z.pickle);
      const std::size_t n = std::min<std::size_t>(pick(1, 65), z.pickle.end - at);
      for (std::size_t k = 0; k < n; ++k) m.bytes[at + k] = byte();
      payload_only = true;
      m.what = "randomise " + std::to_string(n) + " bytes at " + std::to_string(at) + " (" +
               Where(z, at) + ")";
      break;
    }
    default: {  // a large 32-bit value where lengths, counts and offsets live
      static const std::uint32_t kValues[] = {0xffffffffu, 0x7fffffffu, 0x10000000u, 0x00ffffffu};
      const bool in_pickle = pick(0, 2) == 0;
      const Range& r = in_pickle ? z.pickle : z.central_directory;
      const std::size_t at = pick(r.begin, r.end - 4);
      const std::uint32_t v = kValues[pick(0, 4)];
      PutLe32(&m.bytes, at, v);
      payload_only = in_pickle;
      m.what = "write " + std::to_string(v) + " at byte " + std::to_string(at) + " (" +
               Where(z, at) + ")";
      break;
    }
  }
  // Every other cycle of kinds, record-byte mutations get matching CRCs, so that the checks
  // behind the CRC (data.pkl's structure, the tensors, the config) see them too.
  if (payload_only && (i / kKinds) % 2 == 1) {
    RecomputeCrcs(&m.bytes, z);
    m.what += ", CRCs rewritten";
  }
  return m;
}

struct Tally {
  int loaded = 0, refused = 0, nonfinite_outputs = 0;
  double max_seconds = 0, total_seconds = 0, loaded_seconds = 0;
  std::string slowest;
  int count() const { return loaded + refused; }
};

class DetectorLoadTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(kShippedModel)) GTEST_SKIP() << kShippedModel << " absent";
    dir_ = fs::temp_directory_path() / ("skysweep_model_mutation_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    std::ifstream in(kShippedModel, std::ios::binary);
    base_.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    layout_ = ParseZip(base_);
    at::set_num_threads(1);
  }
  void TearDown() override {
    if (!dir_.empty()) fs::remove_all(dir_);
  }

  std::string Write(const std::string& name, const Bytes& bytes) const {
    const std::string path = (dir_ / name).string();
    std::ofstream(path, std::ios::binary)
        .write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    return path;
  }

  // Loads `path`: success (then one small inference) or an InputError of one line naming the
  // file. Returns the error ("" when it loaded).
  std::string Load(const std::string& path, const std::string& what, Tally* tally) {
    std::string error;
    std::unique_ptr<Detector> detector;
    const auto start = std::chrono::steady_clock::now();
    try {
      detector = Detector::Load(path);
    } catch (const InputError& e) {
      error = e.what();
      EXPECT_EQ(error.find('\n'), std::string::npos) << what << ": " << error;
      EXPECT_EQ(error, PrintableLine(error)) << what << ": control or stray bytes in the message";
      EXPECT_NE(error.find(path), std::string::npos) << what << ": " << error;
      if (error.empty()) error = "(empty message)";
    } catch (const std::exception& e) {
      ADD_FAILURE() << what << ": not an InputError: " << e.what();
      error = e.what();
    }
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (verbose_) std::cout << what << " -> " << (detector ? "loaded" : error) << "\n";
    EXPECT_LT(seconds, kMaxLoadSeconds) << what;
    if (tally != nullptr) {
      (detector ? tally->loaded : tally->refused) += 1;
      tally->total_seconds += seconds;
      if (detector) tally->loaded_seconds += seconds;
      if (seconds > tally->max_seconds) tally->max_seconds = seconds, tally->slowest = what;
    }
    if (detector) {
      // A mutation of bytes no check covers (timestamps, attributes, the TorchScript code that
      // the reader skips) loads; the detector must still run.
      ImageU8 image(64, 64, 3);
      for (int y = 0; y < 64; ++y)
        for (int x = 0; x < 64; ++x)
          for (int c = 0; c < 3; ++c)
            image(x, y, c) = static_cast<std::uint8_t>((x * 4 + y * (c + 1)) & 255);
      DetectOptions options;
      options.scale = 1;
      options.num_threads = 1;
      options.score_threshold = 0.05f;
      try {
        for (const Roi& r : detector->Detect(image.view(), options)) {
          if (!(std::isfinite(r.x0) && std::isfinite(r.y0) && std::isfinite(r.x1) &&
                std::isfinite(r.y1) && std::isfinite(r.score)) &&
              tally != nullptr)
            ++tally->nonfinite_outputs;
        }
      } catch (const std::exception& e) {
        ADD_FAILURE() << what << ": loaded, then Detect threw: " << e.what();
      }
    }
    return error;
  }

  // Expects the file to be refused with `part` in the message.
  void ExpectRefused(const std::string& name, const Bytes& bytes, const std::string& part) {
    const std::string path = Write(name, bytes);
    const std::string error = Load(path, name, nullptr);
    EXPECT_FALSE(error.empty()) << name << ": loaded";
    EXPECT_NE(error.find(part), std::string::npos)
        << name << ": expected \"" << part << "\" in \"" << error << "\"";
    fs::remove(path);
  }

  const bool verbose_ = EnvInt("SKYSWEEP_MODEL_MUTATION_VERBOSE", 0) != 0;  // one line per load
  fs::path dir_;
  Bytes base_;
  ZipLayout layout_;
};

TEST_F(DetectorLoadTest, MutatedShippedModelsGiveOneLineErrors) {
  const long rss0 = PeakRssKiB();
  // The unmodified file loads.
  EXPECT_EQ(Load(Write("shipped.skym", base_), "shipped", nullptr), "");
  // Every truncation at a structural boundary, then the seeded random mutations.
  Tally truncations;
  std::vector<std::size_t> lengths = {0,
                                      1,
                                      4,
                                      21,
                                      22,
                                      30,
                                      base_.size() / 2,
                                      base_.size() - 1,
                                      base_.size() - 22,
                                      layout_.central_directory.begin,
                                      layout_.pickle.begin,
                                      layout_.pickle.end};
  for (const ZipEntry& e : layout_.entries) lengths.push_back(e.payload.begin);
  for (const std::size_t n : lengths) {
    const std::string what = "truncate to " + std::to_string(n) + " bytes";
    const std::string path = Write("truncated.skym", base_.substr(0, n));
    EXPECT_NE(Load(path, what, &truncations), "") << what;
    fs::remove(path);
  }
  EXPECT_EQ(truncations.loaded, 0);

  const int count = EnvInt("SKYSWEEP_MODEL_MUTATIONS", 120);
  const unsigned seed = static_cast<unsigned>(EnvInt("SKYSWEEP_MODEL_MUTATION_SEED", 1));
  Tally tally;
  for (int i = 0; i < count; ++i) {
    const Mutation m = Mutate(base_, layout_, i, seed);
    const std::string what =
        "mutation " + std::to_string(i) + " (seed " + std::to_string(seed) + "): " + m.what;
    const std::string path = Write("m" + std::to_string(i) + ".skym", m.bytes);
    Load(path, what, &tally);
    fs::remove(path);
  }
  const long rss_growth = PeakRssKiB() - rss0;
  EXPECT_LT(rss_growth, kMaxRssGrowthKiB);
  std::cout << "model mutations: " << tally.count() << " (seed " << seed << "): " << tally.loaded
            << " loaded, " << tally.refused << " refused, " << tally.nonfinite_outputs
            << " non-finite detections; load time max " << tally.max_seconds << " s ("
            << tally.slowest << "), mean " << tally.total_seconds / std::max(1, tally.count())
            << " s (of the loaded ones " << tally.loaded_seconds / std::max(1, tally.loaded)
            << " s); " << truncations.count() << " boundary truncations refused, max "
            << truncations.max_seconds << " s; peak RSS growth " << rss_growth / 1024 << " MiB\n";
}

// Byte-level faults that LibTorch's own reader turns into hangs, multi-gigabyte allocations or
// reads of uninitialised memory, or does not notice at all.
TEST_F(DetectorLoadTest, ZipAndPickleFieldsAreCheckedBeforeUse) {
  const long rss0 = PeakRssKiB();
  // A flipped bit in a tensor: LibTorch loads it; the record's CRC-32 refuses it.
  Bytes flipped = base_;
  flipped[layout_.tensors[7].begin + 3] ^= 0x10;
  ExpectRefused("crc.skym", flipped, "fails its CRC-32 check");
  // The memo id of a LONG_BINPUT ('r' + 4 bytes) raised to ~2^28 (CRC made to match): LibTorch
  // sizes its memo table by it (15 GB for an id of 0x1d00025d).
  std::size_t put = std::string::npos;
  for (std::size_t at = layout_.pickle.begin; at + 5 <= layout_.pickle.end; ++at) {
    if (base_[at] == 'r' && base_[at + 3] == 0 && base_[at + 4] == 0 && base_[at + 2] >= 1 &&
        base_[at + 2] <= 3) {
      put = at;
      break;
    }
  }
  ASSERT_NE(put, std::string::npos);
  Bytes memo = base_;
  memo[put + 4] = 0x10;
  RecomputeCrcs(&memo, layout_);
  ExpectRefused("memo.skym", memo, "memo id");
  // The BINUNICODE length of config_json's text raised to 2 GB (CRC made to match).
  Bytes length = base_;
  PutLe32(&length, layout_.config.begin - 4, 0x7fffffffu);
  RecomputeCrcs(&length, layout_);
  ExpectRefused("length.skym", length, "bytes left");
  for (const ZipEntry& e : layout_.entries) {
    if (e.name.find("/data/") == std::string::npos) continue;
    // A tensor record's stored and real sizes in its central record both at 2 GB.
    Bytes sizes = base_;
    PutLe32(&sizes, e.central_record.begin + 20, 0x7fffffffu);
    PutLe32(&sizes, e.central_record.begin + 24, 0x7fffffffu);
    ExpectRefused("sizes.skym", sizes, "corrupted zip directory");
    // Its external attributes marking it a directory: LibTorch's reader then hands back the
    // record's buffer unread (uninitialised memory); offsets and sizes still hold, so it loads.
    Bytes attributes = base_;
    PutLe32(&attributes, e.central_record.begin + 38, 0x10);
    EXPECT_EQ(Load(Write("attributes.skym", attributes), "attributes", nullptr), "");
    break;
  }
  EXPECT_LT(PeakRssKiB() - rss0, kMaxRssGrowthKiB);
}

TEST_F(DetectorLoadTest, NonModelFilesAreRefused) {
  ExpectRefused("empty.skym", "", "empty file");
  ExpectRefused("text.skym", "not a model\n", "no zip header");
  ExpectRefused("image.skym", Bytes("\x89PNG\r\n\x1a\n", 8) + Bytes(100, '\0'), "no zip header");
  ExpectRefused("config.skym", base_.substr(layout_.config.begin, layout_.config.size()),
                "no zip header");
  EXPECT_NE(Load((dir_ / "missing.skym").string(), "missing", nullptr).find("cannot open"),
            std::string::npos);
  // Over the size limit: refused from its size (a sparse file; nothing is read).
  const std::string huge = Write("huge.skym", base_.substr(0, 64));
  fs::resize_file(huge, kMaxModelFileBytes + 1);
  EXPECT_NE(Load(huge, "huge", nullptr).find("more than the 1024 MiB a model file may have"),
            std::string::npos);
  fs::remove(huge);
  // A LibTorch archive that is not a detector model.
  torch::serialize::OutputArchive archive;
  archive.write("x", torch::ones({3}));
  const std::string other = (dir_ / "other.skym").string();
  archive.save_to(other);
  EXPECT_NE(Load(other, "other archive", nullptr).find("no config_json"), std::string::npos);
}

// Archives rebuilt from the shipped model's values with one change each.
class RebuiltModelTest : public DetectorLoadTest {
 protected:
  void SetUp() override {
    DetectorLoadTest::SetUp();
    if (IsSkipped()) return;
    values_ = ReadArchiveValues(kShippedModel);
    config_ = DetectorConfig::FromJson(values_.at("config_json").toStringRef(), "shipped");
  }
  using Values = std::map<std::string, c10::IValue>;
  // Writes `values` as a model archive and loads it; returns the error ("" when it loaded).
  std::string LoadRebuilt(const std::string& name, const Values& values) {
    torch::serialize::OutputArchive archive;
    for (const auto& [key, value] : values) {
      if (value.isTensor())
        archive.write(key, value.toTensor());
      else
        archive.write(key, value);
    }
    const std::string path = (dir_ / name).string();
    archive.save_to(path);
    const std::string error = Load(path, name, nullptr);
    fs::remove(path);
    return error;
  }
  void ExpectRebuiltRefused(const std::string& name, const Values& values,
                            const std::string& part) {
    const std::string error = LoadRebuilt(name, values);
    EXPECT_FALSE(error.empty()) << name << ": loaded";
    EXPECT_NE(error.find(part), std::string::npos)
        << name << ": expected \"" << part << "\" in \"" << error << "\"";
  }
  Values WithTensor(const std::string& key, torch::Tensor t) const {
    Values v = values_;
    v[key] = std::move(t);
    return v;
  }
  Values WithConfig(const std::function<void(DetectorConfig*)>& change) const {
    DetectorConfig c = config_;
    change(&c);
    Values v = values_;
    v["config_json"] = c.ToJson();
    return v;
  }
  torch::Tensor Tensor(const std::string& key) const { return values_.at(key).toTensor().clone(); }

  Values values_;
  DetectorConfig config_;
};

TEST_F(RebuiltModelTest, WrongTensorsAreRefusedNamingTheTensor) {
  EXPECT_EQ(LoadRebuilt("rebuilt.skym", values_), "");  // an unchanged rebuild loads
  const std::string conv = "p.backbone.block3.depthwise.weight";
  ExpectRebuiltRefused("shape.skym", WithTensor(conv, Tensor(conv).narrow(0, 0, 8)),
                       "tensor backbone.block3.depthwise.weight has shape");
  ExpectRebuiltRefused("rank.skym", WithTensor(conv, Tensor(conv).flatten()),
                       "tensor backbone.block3.depthwise.weight has shape");
  ExpectRebuiltRefused("double.skym",
                       WithTensor("p.rpn_conv.bias", Tensor("p.rpn_conv.bias").to(torch::kDouble)),
                       "tensor rpn_conv.bias has dtype Double");
  ExpectRebuiltRefused("int.skym",
                       WithTensor("p.rpn_conv.bias", Tensor("p.rpn_conv.bias").to(torch::kInt)),
                       "tensor rpn_conv.bias has dtype Int");
  ExpectRebuiltRefused("mixed.skym", WithTensor(conv, Tensor(conv).to(torch::kFloat)),
                       "but the weights before it are");
  torch::Tensor nan = Tensor(conv).to(torch::kFloat);
  nan.view(-1)[5] = std::nanf("");
  ExpectRebuiltRefused("nan.skym", WithTensor(conv, nan.to(torch::kHalf)),
                       "tensor backbone.block3.depthwise.weight contains non-finite values");
  torch::Tensor inf = Tensor("b.fpn.input_scale").to(torch::kFloat);
  inf[0] = INFINITY;
  ExpectRebuiltRefused("inf.skym", WithTensor("b.fpn.input_scale", inf.to(torch::kHalf)),
                       "buffer fpn.input_scale contains non-finite values");
  Values missing = values_;
  missing.erase("p.cls_score.bias");
  ExpectRebuiltRefused("missing.skym", missing, "missing tensor cls_score.bias");
  ExpectRebuiltRefused("extra.skym", WithTensor("p.extra.weight", torch::ones({4}, torch::kHalf)),
                       "tensor extra.weight is not part of the network");
  ExpectRebuiltRefused("classes.skym",
                       WithTensor("p.cls_score.bias", torch::zeros({3}, torch::kHalf)),
                       "tensor cls_score.bias has shape [3], expected [2]");
  // Two names over one record (what a flipped storage key gives): refused, not read twice.
  const torch::Tensor box = Tensor("p.bbox_pred.bias");
  Values shared = WithTensor("p.bbox_pred.bias", box);
  shared["p.cls_score.bias"] = box.narrow(0, 0, 2);
  ExpectRebuiltRefused("shared.skym", shared, "shares its data record");
  ExpectRebuiltRefused(
      "string.skym",
      [&] {
        Values v = values_;
        v["p.cls_score.bias"] = std::string("weights");
        return v;
      }(),
      "p.cls_score.bias is not a tensor");
}

TEST_F(RebuiltModelTest, ConfigThatDoesNotMatchTheWeightsIsRefusedNamingTheField) {
  ASSERT_TRUE(config_.mask_head);
  ExpectRebuiltRefused("fpn.skym", WithConfig([](DetectorConfig* c) { c->fpn_channels = 96; }),
                       "config_json field fpn_channels is 96 but the weights have 128");
  ExpectRebuiltRefused("anchors.skym", WithConfig([](DetectorConfig* c) {
                         c->anchors.scales = {2, 4};
                       }),
                       "config_json field anchors gives 6 anchors per cell");
  ExpectRebuiltRefused("head.skym", WithConfig([](DetectorConfig* c) { c->box_head_dim = 512; }),
                       "config_json field box_head_dim is 512");
  ExpectRebuiltRefused("pool.skym", WithConfig([](DetectorConfig* c) { c->pool_size = 5; }),
                       "config_json field pool_size is 5");
  ExpectRebuiltRefused("nomask.skym", WithConfig([](DetectorConfig* c) { c->mask_head = false; }),
                       "config_json field mask_head is false but the file holds mask-head weights");
  Values no_mask_weights = values_;
  for (auto it = no_mask_weights.begin(); it != no_mask_weights.end();)
    it = it->first.rfind("p.mask_head.", 0) == 0 ? no_mask_weights.erase(it) : std::next(it);
  ExpectRebuiltRefused(
      "maskless.skym", no_mask_weights,
      "config_json field mask_head is true but the file holds no mask-head weights");
  ExpectRebuiltRefused(
      "backbone.skym", WithConfig([](DetectorConfig* c) {
        c->backbone = BackboneType::kResNet18;
        c->anchors.stride = 16;
        c->roi_pool = RoiPoolType::kMax;
        c->frozen_blocks = 2;
        c->mask_head = false;
      }),
      "config_json field backbone is resnet18 but the file holds no resnet18 weights");
  Values bad_json = values_;
  bad_json["config_json"] = std::string("{\"pool_size\": 7,");
  ExpectRebuiltRefused("json.skym", bad_json, "config_json: invalid JSON");
  Values bad_field = values_;
  bad_field["config_json"] = std::string("{\"pool_size\": 70}");
  ExpectRebuiltRefused("range.skym", bad_field, "pool_size = 70 must be in [2, 32]");
  Values no_config = values_;
  no_config["config_json"] = static_cast<int64_t>(3);
  ExpectRebuiltRefused("noconfig.skym", no_config, "no config_json");
  Values version = values_;
  version["skysweep_model_version"] = static_cast<int64_t>(2);
  ExpectRebuiltRefused("version.skym", version, "model format version 2");
}

// What the trainer writes (training.h checkpoints: a nested optimizer archive, an int, a string)
// passes the structural checks, opens, and loads as a detector.
TEST(PickleStructureTest, TrainingCheckpointsPassTheChecks) {
  struct TempDir {
    fs::path path =
        fs::temp_directory_path() / ("skysweep_model_checkpoint_" + std::to_string(::getpid()));
    TempDir() { fs::create_directories(path); }
    ~TempDir() { fs::remove_all(path); }
  } temp;
  const fs::path& dir = temp.path;
  DetectorConfig config;
  config.backbone = BackboneType::kMobileNetV3Large075;
  config.anchors.stride = 8;
  config.roi_pool = RoiPoolType::kAlign;
  config.fpn_channels = 16;
  config.box_head_dim = 64;
  const std::string model = (dir / "model.skym").string();
  Detector::Create(config, 2)->Save(model, /*float16=*/false);
  const auto values = ReadArchiveValues(model);
  torch::serialize::OutputArchive archive;
  std::vector<torch::Tensor> params;
  for (const auto& [key, value] : values) {
    if (value.isTensor()) {
      archive.write(key, value.toTensor());
      if (key.rfind("p.", 0) == 0) params.push_back(value.toTensor().clone().requires_grad_(true));
    } else {
      archive.write(key, value);
    }
  }
  torch::optim::SGD sgd(params, torch::optim::SGDOptions(0.01).momentum(0.9));
  for (auto& p : params) p.mutable_grad() = torch::ones_like(p);
  sgd.step();
  torch::serialize::OutputArchive optimizer;
  sgd.save(optimizer);
  archive.write("optimizer", optimizer);
  archive.write("iteration", c10::IValue(static_cast<int64_t>(7)));
  archive.write("rng", c10::IValue(std::string("1 2 3")));
  archive.write("scale", c10::IValue(0.25));
  const std::string checkpoint = (dir / "checkpoint.pt").string();
  archive.save_to(checkpoint);
  EXPECT_NO_THROW(CheckArchiveFile(checkpoint));
  EXPECT_NO_THROW(ReadArchiveValues(checkpoint));
  EXPECT_NO_THROW(Detector::Load(checkpoint));
}

TEST(PickleStructureTest, MalformedPicklesAreRefusedBeforeUnpickling) {
  const auto check = [](std::string_view pickle) { return CheckPickleStructure(pickle); };
  // {"a": 1} as LibTorch writes it, and a list in protocol 0's text opcodes.
  const char kDict[] =
      "\x80\x02}q\x00(X\x01\x00\x00\x00"
      "a"
      "K\x01u.";
  EXPECT_EQ(check(std::string_view(kDict, sizeof(kDict) - 1)), "");
  EXPECT_EQ(check("(lp0\nI1\nag0\n0."), "");
  EXPECT_NE(check("\x80\x02.").find("STOP with 0 values"), std::string::npos);
  EXPECT_NE(check("\x80\x02N00.").find("stack underflow"), std::string::npos);
  EXPECT_NE(check("\x80\x02(N\x86.").find("stack underflow"), std::string::npos);  // across a mark
  EXPECT_NE(check("\x80\x02Nr\xff\xff\xff\x7f.").find("memo id 2147483647 skips ahead"),
            std::string::npos);
  EXPECT_NE(check("\x80\x02h\x03.").find("memo id 3 was never stored"), std::string::npos);
  EXPECT_NE(check("\x80\x02X\xff\xff\xff\x7f"
                  "abc.")
                .find("length 2147483647 but 4 bytes left"),
            std::string::npos);
  EXPECT_NE(check("\x80\x02(N").find("no STOP"), std::string::npos);
  EXPECT_NE(check("\x80\x02N.junk").find("4 bytes after STOP"), std::string::npos);
  EXPECT_NE(check("\x80\x02\xff.").find("unknown opcode 0xff"), std::string::npos);
  EXPECT_NE(check("\x80\x02t.").find("no MARK"), std::string::npos);
  EXPECT_NE(check("\x80\x02}(Nu.").find("odd number"), std::string::npos);
  EXPECT_NE(check("\x80\x09N.").find("pickle protocol 9"), std::string::npos);
  const auto only_torch = [](std::string_view module, std::string_view) {
    return module == "torch";
  };
  EXPECT_NE(
      CheckPickleStructure("cos\nsystem\n.", only_torch).find("unexpected global 'os.system'"),
      std::string::npos);
  EXPECT_EQ(CheckPickleStructure("ctorch\nFloatStorage\n.", only_torch), "");
}

}  // namespace
}  // namespace skysweep::detect

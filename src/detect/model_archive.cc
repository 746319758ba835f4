// Defensive reading of LibTorch archives: a zip directory reader that checks every offset, size,
// name and CRC-32 against the file, a structural pass over data.pkl (the opcode table of CPython's
// pickletools, protocols 0..4) before LibTorch's unpickler runs, and a reader that hands the
// unpickler every tensor record at its real size. LibTorch's own zip reader (miniz) checks no
// CRC and returns uninitialised memory for an entry whose attributes mark it a directory. The
// structural pass exists because LibTorch 1.13's unpickler trusts memo ids (it sizes its memo table
// by them: one overwritten byte of a LONG_BINPUT id filled 15 GB for 90 s) and stack depths (a pop
// from an empty stack is undefined behaviour), and reads lengths before checking the bytes are
// there.
#include "model_archive.h"

#include <c10/core/CPUAllocator.h>
#include <caffe2/serialize/versions.h>
#include <torch/csrc/jit/api/compilation_unit.h>
#include <torch/csrc/jit/serialization/storage_context.h>
#include <torch/csrc/jit/serialization/unpickler.h>
#include <zlib.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <memory>
#include <new>
#include <set>
#include <vector>

#include "skysweep/core/error.h"

namespace skysweep::detect {
namespace {
namespace fs = std::filesystem;

using AllowGlobal = std::function<bool(std::string_view, std::string_view)>;

// One pass over a pickle, tracking only the stack depth, the marks and the memo size.
class PickleChecker {
 public:
  PickleChecker(std::string_view bytes, const AllowGlobal& allow_global)
      : bytes_(bytes), allow_global_(allow_global) {}

  std::string Run() {
    while (pos_ < bytes_.size()) {
      at_ = pos_;
      const auto op = static_cast<unsigned char>(bytes_[pos_++]);
      if (!Step(op)) return "byte " + std::to_string(at_) + ": " + error_;
      if (done_) {
        if (pos_ != bytes_.size())
          return "byte " + std::to_string(pos_) + ": " + std::to_string(bytes_.size() - pos_) +
                 " bytes after STOP";
        return "";
      }
    }
    return "byte " + std::to_string(bytes_.size()) + ": no STOP (truncated pickle)";
  }

 private:
  bool Fail(std::string what) {
    error_ = std::move(what);
    return false;
  }
  std::size_t Available() const { return bytes_.size() - pos_; }
  std::size_t AboveMark() const { return depth_ - (marks_.empty() ? 0 : marks_.back()); }

  // Little-endian unsigned argument of k bytes.
  bool Read(int k, std::uint64_t* v) {
    if (Available() < static_cast<std::size_t>(k)) return Fail("argument past the end");
    *v = 0;
    for (int i = 0; i < k; ++i)
      *v |= static_cast<std::uint64_t>(static_cast<unsigned char>(bytes_[pos_ + i])) << (8 * i);
    pos_ += k;
    return true;
  }
  // A length-prefixed payload: a k-byte length, then that many bytes.
  bool Skip(int k, bool is_signed = false) {
    std::uint64_t n = 0;
    if (!Read(k, &n)) return false;
    if (is_signed && k == 4 && n > 0x7fffffffu) return Fail("negative length");
    if (n > Available())
      return Fail("length " + std::to_string(n) + " but " + std::to_string(Available()) +
                  " bytes left");
    pos_ += n;
    return true;
  }
  bool Line(std::string_view* line) {
    const std::size_t end = bytes_.find('\n', pos_);
    if (end == std::string_view::npos) return Fail("unterminated text argument");
    *line = bytes_.substr(pos_, end - pos_);
    pos_ = end + 1;
    return true;
  }
  bool DecimalLine(std::uint64_t* v) {
    std::string_view line;
    if (!Line(&line)) return false;
    if (line.empty() || line.size() > 18) return Fail("bad memo id");
    *v = 0;
    for (char c : line) {
      if (c < '0' || c > '9') return Fail("bad memo id");
      *v = *v * 10 + static_cast<std::uint64_t>(c - '0');
    }
    return true;
  }
  // Pops n values (never across a mark) and pushes `push`.
  bool Stack(std::size_t n, std::size_t push) {
    if (AboveMark() < n) return Fail("stack underflow");
    depth_ = depth_ - n + push;
    return true;
  }
  // Pops everything above the innermost mark and the mark itself; *count = values popped.
  bool PopMark(std::size_t* count) {
    if (marks_.empty()) return Fail("no MARK to pop to");
    *count = depth_ - marks_.back();
    depth_ = marks_.back();
    marks_.pop_back();
    return true;
  }
  bool Put(std::uint64_t id) {
    if (AboveMark() < 1) return Fail("memo put from an empty stack");
    if (id > memo_)
      return Fail("memo id " + std::to_string(id) + " skips ahead of " + std::to_string(memo_));
    if (id == memo_) ++memo_;
    return true;
  }
  bool Get(std::uint64_t id) {
    if (id >= memo_) return Fail("memo id " + std::to_string(id) + " was never stored");
    ++depth_;
    return true;
  }
  bool Global() {
    std::string_view module, name;
    if (!Line(&module) || !Line(&name)) return false;
    if (allow_global_ && !allow_global_(module, name))
      return Fail("unexpected global '" + std::string(module) + "." + std::string(name) + "'");
    ++depth_;
    return true;
  }

  // clang-format off
  // Opcodes by their pickletools names.
  enum Op : unsigned char {
    kMark = '(', kStop = '.', kPop = '0', kPopMark = '1', kDup = '2', kFloat = 'F', kInt = 'I',
    kBinInt = 'J', kBinInt1 = 'K', kLong = 'L', kBinInt2 = 'M', kNone = 'N', kPersId = 'P',
    kBinPersId = 'Q', kReduce = 'R', kString = 'S', kBinString = 'T', kShortBinString = 'U',
    kUnicode = 'V', kBinUnicode = 'X', kAppend = 'a', kBuild = 'b', kGlobal = 'c', kDict = 'd',
    kEmptyDict = '}', kAppends = 'e', kGet = 'g', kBinGet = 'h', kInst = 'i', kLongBinGet = 'j',
    kList = 'l', kEmptyList = ']', kObj = 'o', kPut = 'p', kBinPut = 'q', kLongBinPut = 'r',
    kSetItem = 's', kTuple = 't', kEmptyTuple = ')', kSetItems = 'u', kBinFloat = 'G',
    kProto = 0x80, kNewObj = 0x81, kTuple1 = 0x85, kTuple2 = 0x86, kTuple3 = 0x87,
    kNewTrue = 0x88, kNewFalse = 0x89, kLong1 = 0x8a, kLong4 = 0x8b, kBinBytes = 'B',
    kShortBinBytes = 'C', kShortBinUnicode = 0x8c, kBinUnicode8 = 0x8d, kBinBytes8 = 0x8e,
    kEmptySet = 0x8f, kAddItems = 0x90, kFrozenSet = 0x91, kNewObjEx = 0x92,
    kStackGlobal = 0x93, kMemoize = 0x94, kFrame = 0x95,
  };

  bool Step(unsigned char op) {
    std::uint64_t v = 0;
    std::size_t n = 0;
    std::string_view line;
    switch (op) {
      case kNone: case kNewTrue: case kNewFalse: case kEmptyTuple: case kEmptyList:
      case kEmptyDict: case kEmptySet:
        return Stack(0, 1);
      case kBinInt1: return Read(1, &v) && Stack(0, 1);
      case kBinInt2: return Read(2, &v) && Stack(0, 1);
      case kBinInt: return Read(4, &v) && Stack(0, 1);
      case kBinFloat: return Read(8, &v) && Stack(0, 1);
      case kInt: case kLong: case kFloat: case kString: case kUnicode: case kPersId:
        return Line(&line) && Stack(0, 1);
      case kLong1: case kShortBinString: case kShortBinBytes: case kShortBinUnicode:
        return Skip(1) && Stack(0, 1);
      case kBinString: case kLong4: return Skip(4, /*is_signed=*/true) && Stack(0, 1);
      case kBinBytes: case kBinUnicode: return Skip(4) && Stack(0, 1);
      case kBinUnicode8: case kBinBytes8: return Skip(8) && Stack(0, 1);
      case kMark:
        marks_.push_back(depth_);
        return true;
      case kTuple: case kList: case kFrozenSet: return PopMark(&n) && Stack(0, 1);
      case kDict:
        if (!PopMark(&n)) return false;
        if (n % 2 != 0) return Fail("DICT with an odd number of values");
        return Stack(0, 1);
      case kAppends: case kAddItems: return PopMark(&n) && Stack(1, 1);  // into the container
      case kSetItems:
        if (!PopMark(&n)) return false;
        if (n % 2 != 0) return Fail("SETITEMS with an odd number of values");
        return Stack(1, 1);
      case kPopMark: return PopMark(&n);
      case kObj:  // the class and its arguments above the mark
        if (!PopMark(&n)) return false;
        if (n < 1) return Fail("OBJ without a class");
        return Stack(0, 1);
      case kInst:
        if (!Line(&line) || !Line(&line)) return false;
        return PopMark(&n) && Stack(0, 1);
      case kTuple1: case kBinPersId: return Stack(1, 1);
      case kTuple2: case kAppend: case kReduce: case kBuild: case kNewObj: return Stack(2, 1);
      case kTuple3: case kSetItem: case kNewObjEx: return Stack(3, 1);
      case kPop: return Stack(1, 0);
      case kDup: return Stack(1, 2);
      case kGlobal: return Global();
      case kStackGlobal:  // the names are values on the stack, not checkable here
        if (allow_global_) return Fail("STACK_GLOBAL in an archive that takes only GLOBAL");
        return Stack(2, 1);
      case kGet: return DecimalLine(&v) && Get(v);
      case kBinGet: return Read(1, &v) && Get(v);
      case kLongBinGet: return Read(4, &v) && Get(v);
      case kPut: return DecimalLine(&v) && Put(v);
      case kBinPut: return Read(1, &v) && Put(v);
      case kLongBinPut: return Read(4, &v) && Put(v);
      case kMemoize: return Put(memo_);
      case kProto:
        if (!Read(1, &v)) return false;
        if (v > 4) return Fail("pickle protocol " + std::to_string(v) + " (at most 4 is read)");
        return true;
      case kFrame:  // a length only
        if (!Read(8, &v)) return false;
        if (v > Available()) return Fail("frame longer than the pickle");
        return true;
      case kStop:
        if (!marks_.empty() || depth_ != 1)
          return Fail("STOP with " + std::to_string(depth_) + " values and " +
                      std::to_string(marks_.size()) + " marks on the stack");
        done_ = true;
        return true;
      default: {  // EXT1/2/4 (the extension registry) and protocol 5 among them
        static const char* kHex = "0123456789abcdef";
        return Fail(std::string("unknown opcode 0x") + kHex[op >> 4] + kHex[op & 15]);
      }
    }
  }
  // clang-format on

  std::string_view bytes_;
  const AllowGlobal& allow_global_;
  std::size_t pos_ = 0, at_ = 0, depth_ = 0;
  std::uint64_t memo_ = 0;
  std::vector<std::size_t> marks_;
  bool done_ = false;
  std::string error_;
};

// The globals an OutputArchive's data.pkl holds: modules, tensors and their storages.
bool IsArchiveGlobal(std::string_view module, std::string_view name) {
  static const std::set<std::string_view> kStorages = {
      "HalfStorage", "FloatStorage", "DoubleStorage", "BFloat16Storage", "LongStorage",
      "IntStorage",  "ShortStorage", "CharStorage",   "ByteStorage",     "BoolStorage"};
  // The archive's module and nested ones (a checkpoint's optimizer: "__torch__.___torch_mangle_0").
  if (module == "__torch__" || module.rfind("__torch__.", 0) == 0) return name == "Module";
  if (module == "torch._utils") return name == "_rebuild_tensor_v2";
  if (module == "torch") return kStorages.count(name) > 0;
  return module == "collections" && name == "OrderedDict";
}

std::uint32_t Le(const char* p, int bytes) {
  std::uint32_t v = 0;
  for (int i = 0; i < bytes; ++i)
    v |= static_cast<std::uint32_t>(static_cast<unsigned char>(p[i])) << (8 * i);
  return v;
}

// A LibTorch archive's zip file: the directory read and checked once (every offset, size and
// name against the file's bytes, records stored and disjoint), then records read on demand with
// their CRC-32 checked. LibTorch writes every record under one top folder, stored (uncompressed)
// except its TorchScript code, which it deflates.
class ArchiveFile {
 public:
  struct Record {
    std::uint64_t offset = 0, size = 0;  // of the record's bytes in the file
    std::uint32_t crc = 0;
    bool stored = true;  // false: deflated (LibTorch compresses its TorchScript code)
  };

  explicit ArchiveFile(const std::string& path) : path_(path) {
    std::error_code ec;
    const fs::file_status status = fs::status(path, ec);
    SKYSWEEP_REQUIRE(!ec && fs::is_regular_file(status)) << path << ": cannot open model file";
    size_ = fs::file_size(path, ec);
    SKYSWEEP_REQUIRE(!ec) << path << ": cannot open model file";
    SKYSWEEP_REQUIRE(size_ > 0) << path << ": empty file (0 bytes), not a model";
    SKYSWEEP_REQUIRE(size_ <= kMaxModelFileBytes)
        << path << ": " << size_ << " bytes, more than the " << (kMaxModelFileBytes >> 20)
        << " MiB a model file may have";
    in_.open(path, std::ios::binary);
    SKYSWEEP_REQUIRE(in_.good()) << path << ": cannot open model file";
    SKYSWEEP_REQUIRE(size_ >= 4 && Bytes(0, 4) == std::string("PK\3\4", 4))
        << path << ": not a LibTorch archive (no zip header)";
    ReadDirectory();
  }

  // The record `name` (below the top folder), nullptr when the archive has none.
  const Record* Find(const std::string& name) const {
    const auto it = records_.find(name);
    return it == records_.end() ? nullptr : &it->second;
  }
  const std::map<std::string, Record>& records() const { return records_; }

  // A stored record's bytes into `out` (record.size bytes), their CRC-32 checked.
  void Read(const std::string& name, const Record& r, char* out) {
    SKYSWEEP_REQUIRE(r.stored) << path_ << ": record " << FirstLine(name)
                               << " is compressed (LibTorch stores the records it reads)";
    in_.seekg(static_cast<std::streamoff>(r.offset));
    SKYSWEEP_REQUIRE(in_.read(out, static_cast<std::streamsize>(r.size)))
        << path_ << ": cannot read record " << FirstLine(name);
    const auto crc = static_cast<std::uint32_t>(
        crc32_z(crc32_z(0, nullptr, 0), reinterpret_cast<const Bytef*>(out), r.size));
    SKYSWEEP_REQUIRE(crc == r.crc) << path_ << ": record " << FirstLine(name)
                                   << " fails its CRC-32 check (the file is corrupted)";
  }
  std::string ReadString(const std::string& name) {
    const Record* r = Find(name);
    SKYSWEEP_REQUIRE(r != nullptr)
        << path_ << ": not a LibTorch archive (no " << name << " record)";
    std::string out(r->size, '\0');
    Read(name, *r, out.data());
    return out;
  }

 private:
  std::string Bytes(std::uint64_t at, std::uint64_t n) {
    std::string out(n, '\0');
    in_.seekg(static_cast<std::streamoff>(at));
    SKYSWEEP_REQUIRE(in_.read(out.data(), static_cast<std::streamsize>(n)))
        << path_ << ": cannot read " << n << " bytes at byte " << at;
    return out;
  }

  void ReadDirectory() {
    const auto bad = [&](const std::string& what) {
      SKYSWEEP_FAIL() << path_ << ": corrupted zip directory (" << what << ")";
    };
    // The end record: 22 bytes and a comment of at most 64 KiB at the end of the file.
    const std::uint64_t tail_size = std::min<std::uint64_t>(size_, 22 + 0xffff);
    const std::string tail = Bytes(size_ - tail_size, tail_size);
    std::size_t end = std::string::npos;
    if (tail.size() >= 22) {
      for (std::size_t i = tail.size() - 21; i-- > 0;) {
        if (Le(&tail[i], 4) == 0x06054b50u && Le(&tail[i + 20], 2) == tail.size() - i - 22) {
          end = i;
          break;
        }
      }
    }
    SKYSWEEP_REQUIRE(end != std::string::npos)
        << path_ << ": not a LibTorch archive (no zip end record: truncated file?)";
    const char* e = &tail[end];
    const std::uint64_t end_offset = size_ - tail_size + end;
    const std::uint32_t count = Le(e + 10, 2), dir_size = Le(e + 12, 4), dir_offset = Le(e + 16, 4);
    if (Le(e + 4, 2) != 0 || Le(e + 6, 2) != 0 || Le(e + 8, 2) != count)
      bad("a multi-disk archive");
    if (count == 0xffff || dir_size == 0xffffffffu || dir_offset == 0xffffffffu)
      bad("zip64 sizes, beyond what a model file holds");
    if (std::uint64_t{dir_offset} + dir_size > end_offset)
      bad("the directory of " + std::to_string(dir_size) + " bytes at " +
          std::to_string(dir_offset) + " overlaps its end record at " + std::to_string(end_offset));
    const std::string dir = Bytes(dir_offset, dir_size);
    std::string top;  // the archive's top folder, with its '/'
    std::vector<std::pair<std::uint64_t, std::uint64_t>> extents;  // [local header, end of data)
    std::size_t at = 0;
    for (std::uint32_t k = 0; k < count; ++k) {
      const std::string entry = "entry " + std::to_string(k);
      if (dir.size() - at < 46 || Le(&dir[at], 4) != 0x02014b50u) bad(entry + ": no header");
      const char* h = &dir[at];
      const std::uint32_t flags = Le(h + 8, 2), method = Le(h + 10, 2), crc = Le(h + 16, 4),
                          packed = Le(h + 20, 4), size = Le(h + 24, 4), name_len = Le(h + 28, 2),
                          extra_len = Le(h + 30, 2), comment_len = Le(h + 32, 2),
                          disk = Le(h + 34, 2), local = Le(h + 42, 4);
      const std::size_t entry_size = 46u + name_len + extra_len + comment_len;
      if (dir.size() - at < entry_size) bad(entry + ": runs past the directory");
      const std::string name = dir.substr(at + 46, name_len);
      at += entry_size;
      const std::string named = entry + " (" + FirstLine(name) + ")";
      if (flags & 1u) bad(named + ": encrypted");
      if (method != 0 && method != 8) bad(named + ": unknown method " + std::to_string(method));
      if (method == 0 && packed != size)
        bad(named + ": stored sizes " + std::to_string(packed) + " and " + std::to_string(size) +
            " differ");
      if (disk != 0 || packed == 0xffffffffu || size == 0xffffffffu || local == 0xffffffffu)
        bad(named + ": zip64 fields");
      if (top.empty()) top = name.substr(0, name.find('/') + 1);
      if (top.size() < 2 || name.size() <= top.size() || name.compare(0, top.size(), top) != 0)
        bad(named + ": not in the archive's folder");
      // The local header: a signature and the same name; sizes come from the directory (LibTorch
      // writes them after the data).
      if (std::uint64_t{local} + 30 > dir_offset) bad(named + ": local header past the directory");
      const std::string header = Bytes(local, 30);
      const std::uint64_t data =
          std::uint64_t{local} + 30 + Le(&header[26], 2) + Le(&header[28], 2);
      if (Le(header.data(), 4) != 0x04034b50u || Le(&header[26], 2) != name_len ||
          Bytes(std::uint64_t{local} + 30, name_len) != name)
        bad(named + ": its local header does not match");
      if (data + packed > dir_offset) bad(named + ": data past the directory");
      SKYSWEEP_REQUIRE(
          records_.emplace(name.substr(top.size()), Record{data, packed, crc, method == 0}).second)
          << path_ << ": corrupted zip directory (record " << FirstLine(name) << " twice)";
      extents.emplace_back(local, data + packed);
    }
    if (at != dir.size()) bad(std::to_string(dir.size() - at) + " bytes after the last entry");
    std::sort(extents.begin(), extents.end());
    for (std::size_t k = 1; k < extents.size(); ++k)
      if (extents[k].first < extents[k - 1].second)
        bad("records overlap at byte " + std::to_string(extents[k].first));
  }

  std::string path_;
  std::ifstream in_;
  std::uint64_t size_ = 0;
  std::map<std::string, Record> records_;
};

// Checks data.pkl's structure; returns it.
std::string CheckedPickle(ArchiveFile& archive, const std::string& path, const AllowGlobal& allow) {
  std::string pickle = archive.ReadString("data.pkl");
  const std::string error = CheckPickleStructure(pickle, allow);
  SKYSWEEP_REQUIRE(error.empty()) << path << ": corrupted data.pkl (" << error << ")";
  return pickle;
}

// Runs `body`, turning every LibTorch / standard-library failure into a one-line InputError.
template <typename Body>
auto Guarded(const std::string& path, Body&& body) -> decltype(body()) {
  try {
    return body();
  } catch (const InputError&) {
    throw;
  } catch (const c10::Error& e) {
    SKYSWEEP_FAIL() << path << ": not a readable LibTorch archive ("
                    << FirstLine(e.what_without_backtrace()) << ")";
  } catch (const std::bad_alloc&) {
    SKYSWEEP_FAIL() << path << ": out of memory while reading the archive";
  } catch (const std::exception& e) {
    SKYSWEEP_FAIL() << path << ": not a readable LibTorch archive (" << FirstLine(e.what()) << ")";
  }
}

bool CheckedMul(std::uint64_t a, std::uint64_t b, std::uint64_t* out) {
  return !__builtin_mul_overflow(a, b, out);
}

}  // namespace

std::string CheckPickleStructure(std::string_view bytes, const AllowGlobal& allow_global) {
  return PickleChecker(bytes, allow_global).Run();
}

std::string PrintableLine(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size();) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c < 0x80) {
      out += (c < 0x20 || c == 0x7f) ? ' ' : static_cast<char>(c);
      ++i;
      continue;
    }
    // A well-formed UTF-8 sequence (a path may hold one) is kept; a stray byte becomes '?'.
    const std::size_t n = c >= 0xc2 && c <= 0xdf   ? 2
                          : c >= 0xe0 && c <= 0xef ? 3
                          : c >= 0xf0 && c <= 0xf4 ? 4
                                                   : 0;
    bool valid = n > 0 && i + n <= text.size();
    for (std::size_t k = 1; valid && k < n; ++k)
      valid = (static_cast<unsigned char>(text[i + k]) & 0xc0) == 0x80;
    if (valid) {
      out.append(text.substr(i, n));
      i += n;
    } else {
      out += '?';
      ++i;
    }
  }
  return out;
}

std::string FirstLine(std::string_view message) {
  std::string line = PrintableLine(message.substr(0, message.find('\n')));
  // LibTorch's assertions ask for a bug report; here they describe a corrupted file.
  static const std::string_view kReport = ", please report a bug to PyTorch.";
  if (const std::size_t at = line.find(kReport); at != std::string::npos)
    line.erase(at, kReport.size());
  if (line.size() > 200) line = line.substr(0, 200) + "...";
  return line;
}

bool TensorFitsItsStorage(const torch::Tensor& t) {
  if (!t.defined() || t.layout() != torch::kStrided || !t.device().is_cpu() || t.is_quantized())
    return false;
  if (!t.has_storage()) return false;
  const int64_t offset = t.storage_offset();
  if (offset < 0) return false;
  std::uint64_t last = static_cast<std::uint64_t>(offset);  // element index of the last element
  for (int64_t d = 0; d < t.dim(); ++d) {
    const int64_t size = t.sizes()[d], stride = t.strides()[d];
    if (size < 0) return false;
    if (size == 0) return true;  // no element is read
    if (size == 1) continue;
    if (stride < 0) return false;
    std::uint64_t reach = 0;
    if (!CheckedMul(static_cast<std::uint64_t>(size - 1), static_cast<std::uint64_t>(stride),
                    &reach) ||
        __builtin_add_overflow(last, reach, &last))
      return false;
  }
  std::uint64_t bytes = 0;
  if (!CheckedMul(last + 1, t.element_size(), &bytes)) return false;
  return bytes <= t.storage().nbytes() && t.storage().data() != nullptr;
}

void CheckArchiveFile(const std::string& path) {
  ArchiveFile archive(path);
  Guarded(path, [&] {
    std::vector<char> buffer;
    for (const auto& [name, record] : archive.records()) {
      if (!record.stored) continue;  // TorchScript code: LibTorch inflates and compiles it
      buffer.resize(record.size);
      archive.Read(name, record, buffer.data());
    }
    CheckedPickle(archive, path, nullptr);
  });
}

std::map<std::string, c10::IValue> ReadArchiveValues(const std::string& path) {
  ArchiveFile archive(path);
  return Guarded(path, [&] {
    const std::string pickle = CheckedPickle(archive, path, IsArchiveGlobal);
    const std::string version_text = archive.ReadString("version");
    std::uint64_t version = 0;
    for (const char c : version_text.substr(0, version_text.find_last_not_of(" \n\r") + 1)) {
      SKYSWEEP_REQUIRE(c >= '0' && c <= '9' && version < 1000)
          << path << ": not a LibTorch archive (bad version record)";
      version = version * 10 + static_cast<std::uint64_t>(c - '0');
    }
    SKYSWEEP_REQUIRE(version >= caffe2::serialize::kMinSupportedFileFormatVersion &&
                     version <= caffe2::serialize::kMaxSupportedFileFormatVersion)
        << path << ": LibTorch archive format version " << version << " (this build reads "
        << caffe2::serialize::kMinSupportedFileFormatVersion << " to "
        << caffe2::serialize::kMaxSupportedFileFormatVersion << ")";
    // Every tensor record up front, at its size in the zip directory: the unpickler takes
    // storages from this context instead of sizing them by the pickle's own element counts.
    auto storages = std::make_shared<torch::jit::DeserializationStorageContext>();
    for (const auto& [name, record] : archive.records()) {
      if (name.rfind("data/", 0) != 0) continue;
      at::DataPtr data = c10::GetCPUAllocator()->allocate(record.size);
      archive.Read(name, record, static_cast<char*>(data.get()));
      storages->addStorage(name.substr(5),
                           c10::Storage(c10::Storage::use_byte_size_t(), record.size,
                                        std::move(data), nullptr, false));
    }
    // The archive's classes (the module holding the values, nested modules) as attribute-less
    // types; each object's state, a name -> value dict, is kept aside.
    auto unit = std::make_shared<torch::jit::CompilationUnit>();
    std::vector<std::pair<c10::intrusive_ptr<c10::ivalue::Object>, c10::IValue>> states;
    const torch::jit::TypeResolver resolve = [&](const c10::QualifiedName& name) {
      return c10::StrongTypePtr(unit, c10::ClassType::create(name, unit, /*is_module=*/true));
    };
    const torch::jit::ObjLoader load = [&](const c10::StrongTypePtr& type, c10::IValue state) {
      auto object = c10::ivalue::Object::create(type, 0);
      states.emplace_back(object, std::move(state));
      return object;
    };
    std::size_t read = 0;
    torch::jit::Unpickler unpickler(
        [&](char* buffer, std::size_t n) {
          n = std::min(n, pickle.size() - read);
          std::copy_n(pickle.data() + read, n, buffer);
          read += n;
          return n;
        },
        resolve, load,
        [&](const std::string& key) -> at::DataPtr {
          throw InputError(path + ": data.pkl names record data/" + FirstLine(key) +
                           ", which the archive lacks");
        },
        c10::Device(c10::kCPU), /*use_storage_device=*/false,
        torch::jit::Unpickler::defaultTypeParser, storages);
    unpickler.set_version(version);
    const c10::IValue root = unpickler.parse_ivalue();
    const c10::IValue* state = nullptr;
    for (const auto& [object, value] : states)
      if (root.isObject() && root.toObject().get() == object.get()) state = &value;
    SKYSWEEP_REQUIRE(state != nullptr && state->isGenericDict())
        << path << ": not a skysweep model (the archive holds no named values)";
    std::map<std::string, c10::IValue> values;
    std::set<const void*> seen_storages;
    for (const auto& item : state->toGenericDict()) {
      SKYSWEEP_REQUIRE(item.key().isString()) << path << ": a value without a name";
      const std::string& name = item.key().toStringRef();
      const c10::IValue& value = item.value();
      if (value.isTensor()) {
        const torch::Tensor& t = value.toTensor();
        SKYSWEEP_REQUIRE(TensorFitsItsStorage(t))
            << path << ": tensor " << FirstLine(name) << " reaches past its stored data";
        // OutputArchive writes one record per tensor; a shared one is a corrupted record key.
        SKYSWEEP_REQUIRE(t.numel() == 0 || seen_storages.insert(t.storage().data()).second)
            << path << ": tensor " << FirstLine(name) << " shares its data record with another";
      }
      values.emplace(name, value);
    }
    return values;
  });
}

}  // namespace skysweep::detect

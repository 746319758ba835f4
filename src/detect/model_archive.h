// Defensive reading of LibTorch archives (model files, training checkpoints): the file's size, its
// zip records and its pickle are checked against the bytes that are really there before LibTorch
// parses them, so a truncated or corrupted file gives one line naming it instead of a crash, a
// hang or a multi-gigabyte allocation (private; LibTorch).
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <string_view>

namespace skysweep::detect {

// Model files and checkpoints larger than this are refused before anything is read (the largest
// network, VGG-16 in float32, is ~0.55 GB).
inline constexpr std::uintmax_t kMaxModelFileBytes = std::uintmax_t{1} << 30;

// Checks that `bytes` is one well-formed pickle (protocols 0..4) before an unpickler runs on it:
// every opcode known, every argument and length-prefixed string within the bytes, no pop from an
// empty stack or across a mark, memo ids sequential (PUT id <= memo size, GET id < memo size),
// exactly one value left at STOP and nothing after it. `allow_global` (optional) accepts or
// refuses each GLOBAL "module", "name" pair (STACK_GLOBAL is then refused). Returns "" when the
// pickle is well formed, else a one-line reason ("byte N: ...").
std::string CheckPickleStructure(
    std::string_view bytes,
    const std::function<bool(std::string_view module, std::string_view name)>& allow_global = {});

// The checks every reader of a LibTorch archive runs first: InputError "<path>: ..." when the file
// is missing, empty, over kMaxModelFileBytes or not a zip archive, when its zip directory is
// inconsistent (offsets, sizes or names outside the file, overlapping or compressed records), a
// record fails its CRC-32 check, or data.pkl is malformed (CheckPickleStructure).
void CheckArchiveFile(const std::string& path);

// The top-level values of a torch::serialize archive written by OutputArchive (name -> tensor,
// string, number or nested module), read without compiling the archive's TorchScript code, after
// the checks of CheckArchiveFile on the records it reads: tensors keep the storage of their zip
// record (its real size), and each must lie inside it, in a record of its own. Only the globals
// such archives use are accepted. InputError naming the file.
std::map<std::string, c10::IValue> ReadArchiveValues(const std::string& path);

// `text` with control characters (line breaks included) as spaces and bytes that are not
// well-formed UTF-8 as '?': safe to print as one line.
std::string PrintableLine(std::string_view text);
// The first line of a LibTorch message, PrintableLine'd, at most ~200 characters.
std::string FirstLine(std::string_view message);

// Whether `t`'s sizes, strides and storage offset stay inside its storage (no read past the bytes
// that were loaded); false also for negative sizes or strides and for arithmetic overflow.
bool TensorFitsItsStorage(const torch::Tensor& t);

}  // namespace skysweep::detect

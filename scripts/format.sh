#!/usr/bin/env bash
# clang-format (Debian's clang-format-14, .clang-format at the root) over the C++ sources.
#   scripts/format.sh          reformat in place            (make format)
#   scripts/format.sh --check  list unformatted files, exit 1 when there are any (make format-check)
# Files under concurrent rework are left out until that work is merged (list below). The tree
# is not yet reformatted as a whole, so format-check is not part of .ci/run yet (3 s when it is).
set -euo pipefail
cd "$(dirname "$0")/.."
clang_format="${CLANG_FORMAT:-$(command -v clang-format-14 || command -v clang-format || true)}"
if [[ -z "${clang_format}" ]]; then
  echo "format.sh: clang-format-14 not found (scripts/install-deps.sh installs it)" >&2
  exit 2
fi
excluded='^(src/detect/|apps/commands/(train|detect|eval_detect)\.cc$|src/pipeline/(roi_source_detector|frame_feed)\.cc$|src/io/(sparse_model|strecha|depth_io|image_io|roi_json|point_cloud)\.cc$|src/core/roi\.cc$|src/depth/cost_avx(2|512)\.cc$)'
mapfile -t files < <(git ls-files '*.cc' '*.h' | grep -Ev "${excluded}")
if [[ "${1:-}" == "--check" ]]; then
  # One clang-format process for all files; each violation is reported as "FILE:LINE:COL: ...".
  bad=$("${clang_format}" --dry-run "${files[@]}" 2>&1 | grep -oE '^[^: ]+\.(cc|h):' | sort -u |
        tr -d ':' || true)
  if [[ -n "${bad}" ]]; then
    printf 'not clang-formatted (run make format):\n%s\n' "${bad}" | sed '2,$s/^/  /'
    exit 1
  fi
  echo "format-check: ${#files[@]} files clean"
else
  "${clang_format}" -i "${files[@]}"
fi

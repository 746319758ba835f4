#!/usr/bin/env bash
# clang-format (Debian's clang-format-14, .clang-format at the root) over the C++ sources.
#   scripts/format.sh          reformat in place            (make format)
#   scripts/format.sh --check  list unformatted files, exit 1 when there are any (make format-check)
# .ci/run runs the check (a few seconds).
set -euo pipefail
cd "$(dirname "$0")/.."
clang_format="${CLANG_FORMAT:-$(command -v clang-format-14 || command -v clang-format || true)}"
if [[ -z "${clang_format}" ]]; then
  echo "format.sh: clang-format-14 not found (scripts/install-deps.sh installs it)" >&2
  exit 2
fi
mapfile -t files < <(git ls-files '*.cc' '*.h' '*.cu')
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

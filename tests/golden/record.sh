#!/usr/bin/env bash
# Record the golden outputs of tests/golden/cases.txt with a built flexlink binary:
#   tests/golden/record.sh target/release/flexlink [NAME...]
# (with NAMEs, only those cases are recorded again: a deliberate change of output, named in the
# commit that re-records it)
# Each case NAME gets tests/golden/NAME/: stdout.txt, exit.txt and the files the case wrote
# under {out}. Run from anywhere; the cases run from the repository root.
set -euo pipefail
bin=$(realpath "$1")
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
cd "$root"
grep -v '^#' "$here/cases.txt" | grep -v '^\s*$' | while IFS='|' read -r name args; do
  name=$(echo "$name" | xargs)
  if [ "$#" -gt 1 ] && ! printf '%s\n' "${@:2}" | grep -qx "$name"; then continue; fi
  dest="$here/$name"
  rm -rf "$dest"; mkdir -p "$dest"
  tmp=$(mktemp -d)
  out="$tmp/out"
  a=${args//\{out\}/$out}
  set +e
  # shellcheck disable=SC2086
  eval "\"$bin\" $a" >"$dest/stdout.txt" 2>"$tmp/stderr"
  echo $? >"$dest/exit.txt"
  set -e
  if [ -d "$out" ]; then mkdir -p "$dest/files"; cp -r "$out"/. "$dest/files/"
  elif [ -f "$out" ]; then mkdir -p "$dest/files"; cp "$out" "$dest/files/out"; fi
  rm -rf "$tmp"
  echo "$name: exit $(cat "$dest/exit.txt"), $(du -sh "$dest" | cut -f1)"
done

#!/usr/bin/env bash
# Runs every shell block of README.md and docs/*.md whose fence is marked ```sh runnable, so the
# documented commands cannot drift from the tools. Each block runs
#   - in a fresh empty temporary directory, with pipelines/ and examples/ of the checkout linked into it (blocks
#     are written as if run from the checkout root, e.g. `make -f pipelines/nuscenes.mk ...`);
#   - under bash with `set -euo pipefail`, so any failing command fails the block;
#   - with PATH=BIN:$PATH, and BIN exported (the make DAGs read it for their tools' directory).
# The first non-zero exit fails the test, naming the file and line of the block and showing the
# end of its output. A fence line that mentions "runnable" in any other spelling, an unclosed
# runnable block, or no runnable block at all is an error too. Before the real blocks, the script
# checks itself on planted documents: a passing block must pass, and a block that fails in its
# middle, through a pipe, or on an unset variable must fail and be named by file and line.
#
# Usage: runnable_docs_test.sh SOURCE_DIR BIN_DIR
# Environment: DOCS_BLOCK_TIMEOUT_S (per block, default 300).
set -euo pipefail
[ $# -eq 2 ] || { echo "usage: $0 SOURCE_DIR BIN_DIR" >&2; exit 2; }
src=$(cd "$1" && pwd)
bin=$(cd "$2" && pwd)
timeout_s=${DOCS_BLOCK_TIMEOUT_S:-300}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# extract DOC NAME OUTDIR: writes OUTDIR/NNN.sh for each runnable block of DOC and appends
# "OUTDIR/NNN.sh NAME:LINE" to OUTDIR/index (LINE: the opening fence). Exit 1 on a malformed mark.
extract() {
  local doc=$1 name=$2 out=$3
  mkdir -p "$out"
  : > "$out/index"
  awk -v out="$out" -v name="$name" '
    function fence_info(line) { sub(/^[ \t]*```/, "", line); sub(/[ \t]+$/, "", line); return line }
    /^[ \t]*```/ {
      if (in_fence) {
        if ($0 ~ /^[ \t]*```[ \t]*$/) {        # a closing fence
          if (run) { close(file); run = 0 }
          in_fence = 0
        }
        else if (run) print > file            # a ``` line with text inside a block: content
        next
      }
      in_fence = 1
      info = fence_info($0)
      if (info == "sh runnable") {
        n++
        file = sprintf("%s/%03d.sh", out, n)
        printf "" > file
        printf "%s %s:%d\n", file, name, NR >> (out "/index")
        run = 1; start = NR
      } else if (info ~ /runnable/) {
        printf "%s:%d: unknown runnable mark \"%s\" (write ```sh runnable)\n", name, NR, $0 > "/dev/stderr"
        bad = 1
      }
      next
    }
    run { print > file }
    END {
      if (run) { printf "%s:%d: runnable block is not closed\n", name, start > "/dev/stderr"; exit 1 }
      if (bad) exit 1
    }
  ' "$doc"
}

# run_block SCRIPT WHERE LOG: 0 when the block passes.
run_block() {
  local script=$1 where=$2 log=$3 dir
  dir=$(mktemp -d "$work/run.XXXXXX")
  ln -s "$src/pipelines" "$dir/pipelines"
  ln -s "$src/examples" "$dir/examples"
  { echo "set -euo pipefail"; cat "$script"; } > "$dir.sh"
  (cd "$dir" && PATH="$bin:$PATH" BIN="$bin" timeout "$timeout_s" bash "$dir.sh") > "$log" 2>&1
}

# run_all INDEX: runs every block listed; on the first failure prints FAIL with its place and
# returns 1.
run_all() {
  local index=$1 script where log rc start
  while read -r script where; do
    log=$script.log
    start=$(date +%s)
    if run_block "$script" "$where" "$log"; then
      echo "ok   $where ($(( $(date +%s) - start )) s)"
    else
      rc=$?
      echo "FAIL $where: the block exited with $rc$([ "$rc" = 124 ] && echo " (timed out after $timeout_s s)")" >&2
      echo "---- last lines of its output:" >&2
      tail -n 40 "$log" >&2
      return 1
    fi
  done < "$index"
}

# --- self-check on planted documents ----------------------------------------------------------
self=$work/self
mkdir -p "$self"
cat > "$self/good.md" <<'EOF'
Text.

```sh runnable
echo hello > file.txt
grep -q hello file.txt
```

```sh
false    # not runnable: never run
```
EOF
plant_failing() {  # plant_failing FILE BODY: a document whose second runnable block (line 7) fails
  printf 'Intro.\n\n```sh runnable\ntrue\n```\n\n```sh runnable\n%s\necho after\n```\n' "$2" > "$1"
}
plant_failing "$self/middle.md" "false"
plant_failing "$self/pipe.md" "false | cat"
plant_failing "$self/unset.md" 'echo "$no_such_variable_here"'
printf '```bash runnable\ntrue\n```\n' > "$self/misspelled.md"
printf '```sh runnable\ntrue\n' > "$self/unclosed.md"

extract "$self/good.md" good.md "$self/good" || { echo "FAIL self-check: good.md did not extract" >&2; exit 1; }
[ "$(wc -l < "$self/good/index")" = 1 ] || { echo "FAIL self-check: good.md should have 1 runnable block" >&2; exit 1; }
run_all "$self/good/index" > /dev/null || { echo "FAIL self-check: a passing block failed" >&2; exit 1; }
for case in middle pipe unset; do
  extract "$self/$case.md" "$case.md" "$self/$case" || { echo "FAIL self-check: $case.md did not extract" >&2; exit 1; }
  if run_all "$self/$case/index" > /dev/null 2> "$self/$case.err"; then
    echo "FAIL self-check: the planted failing block of $case.md passed" >&2; exit 1
  fi
  grep -q "^FAIL $case.md:7:" "$self/$case.err" \
    || { echo "FAIL self-check: the failure in $case.md was not named as $case.md:7" >&2; cat "$self/$case.err" >&2; exit 1; }
done
for case in misspelled unclosed; do
  if extract "$self/$case.md" "$case.md" "$self/$case" 2> /dev/null; then
    echo "FAIL self-check: $case.md was accepted" >&2; exit 1
  fi
done
echo "self-check: planted blocks pass and fail as they should"

# --- the documents ----------------------------------------------------------------------------
total=0
docs=("$src/README.md")
for f in "$src"/docs/*.md; do [ -e "$f" ] && docs+=("$f"); done
for doc in "${docs[@]}"; do
  name=${doc#"$src/"}
  out=$work/blocks/${name//\//_}
  extract "$doc" "$name" "$out" || { echo "FAIL $name: malformed runnable block (above)" >&2; exit 1; }
  n=$(wc -l < "$out/index")
  total=$((total + n))
  [ "$n" -gt 0 ] || continue
  run_all "$out/index" || exit 1
done
[ "$total" -gt 0 ] || { echo "FAIL: no \`\`\`sh runnable block in README.md or docs/*.md" >&2; exit 1; }
echo "all $total runnable blocks of ${#docs[@]} documents passed"

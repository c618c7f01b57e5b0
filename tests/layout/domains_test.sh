#!/usr/bin/env bash
# The domains under lib/ form a layering: no chain of includes leads from a domain back to
# itself (clip -> command -> clip was one, when the released-records layout lived in clip).
# Usage: domains_test.sh SOURCE_DIR. tsort finds the cycles; the checker checks itself first on a
# planted one.
set -euo pipefail
src=$1

# "from to" for every include of another domain's header in lib/<from>/.
edges() {
  local lib=$1 f from to
  while IFS= read -r f; do
    from=${f#"$lib"/}
    from=${from%%/*}
    while IFS= read -r to; do
      [[ -d "$lib/$to" && "$to" != "$from" ]] && echo "$from $to"
    done < <(sed -n 's|^#include "\([a-z_]*\)/.*|\1|p' "$f")
  done < <(find "$lib" -name '*.h' -o -name '*.cc' | sort)
  return 0
}

# Succeeds when the edges form no cycle; prints tsort's report of the loops otherwise.
acyclic() {
  local out
  out=$( (edges "$1" | sort -u | tsort >/dev/null) 2>&1) || true
  [[ -z "$out" ]] || { echo "$out"; return 1; }
}

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$tmp/lib/a" "$tmp/lib/b"
printf '#include "b/x.h"\n' > "$tmp/lib/a/y.cc"
printf '#include "a/y.h"\n' > "$tmp/lib/b/x.cc"
if acyclic "$tmp/lib" >/dev/null; then
  echo "FAIL: the checker missed a planted cycle a -> b -> a"; exit 1
fi

if ! report=$(acyclic "$src/lib"); then
  echo "FAIL: the domains under lib/ include each other in a cycle:"; echo "$report"; exit 1
fi
echo "lib/: $(edges "$src/lib" | sort -u | wc -l) include edges between $(ls -d "$src"/lib/*/ | wc -l) domains, no cycle"
edges "$src/lib" | sort -u | tsort | tac | tr '\n' ' '; echo "(lowest first)"

#!/usr/bin/env bash
# The layers of lib/driver (lib/driver/CMakeLists.txt) include only the layers below them, and
# libtorch only where the build gives it. Usage: layering_test.sh SOURCE_DIR
#   data     -> data
#   kernels  -> kernels
#   options  -> data (options.h, summary_json.h)
#   model    -> data, kernels, options, model
#   train    -> data, kernels, options, model, train
#   sample   -> data, kernels, options, model, sample
# Outside lib/driver, only driver.h, options.h, summary_json.h and data/ (torch-free) may be included.
# The checker checks itself first: a tree with one upward include must be refused.
set -euo pipefail
src=$1

# Prints "file: include" for every include of lib/driver in `tree` that its layer may not have.
violations() {
  local tree=$1 f inc layer allowed
  while IFS= read -r f; do
    rel=${f#"$tree"/}
    case $rel in
      lib/driver/data/*) allowed="data/" ;;
      lib/driver/kernels/*) allowed="kernels/" ;;
      lib/driver/options.*|lib/driver/summary_json.*) allowed="data/ options.h summary_json.h" ;;
      lib/driver/driver.h) allowed="data/ options.h train/collective_launch.h" ;;
      lib/driver/model/*) allowed="data/ kernels/ options.h model/" ;;
      lib/driver/train/*) allowed="data/ kernels/ options.h model/ train/" ;;
      lib/driver/sample/*) allowed="data/ kernels/ options.h model/ sample/" ;;
      lib/driver/*) continue ;;  # the top: entry points and model kinds include every layer
      *) allowed="driver.h options.h summary_json.h data/" ;;  # what tools and other domains may read
    esac
    while IFS= read -r inc; do
      [[ -z "$inc" ]] && continue
      ok=0
      for a in $allowed; do
        if [[ "$inc" == "$a"* ]]; then ok=1; fi
      done
      ((ok)) || echo "$rel: includes driver/$inc"
    done < <(sed -n 's|^#include "driver/\([^"]*\)".*|\1|p' "$f")
    case $rel in
      lib/driver/data/*|lib/driver/kernels/*|lib/driver/options.*|lib/driver/driver.h|lib/[!d]*|cmd/*)
        if grep -qE '^#include <(torch|ATen|c10)/' "$f"; then echo "$rel: includes libtorch"; fi ;;
    esac
  done < <(find "$tree/lib" "$tree/cmd" -name '*.h' -o -name '*.cc' | sort)
}

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$tmp/lib/driver/sample" "$tmp/lib/driver/data" "$tmp/cmd"
printf '#include "driver/train/collective.h"\n' > "$tmp/lib/driver/sample/bad.cc"
printf '#include <torch/torch.h>\n' > "$tmp/lib/driver/data/bad.cc"
self=$(violations "$tmp")
if [[ "$self" != *"sample/bad.cc: includes driver/train/collective.h"* || "$self" != *"data/bad.cc: includes libtorch"* ]]; then
  echo "FAIL: the checker let through a planted violation:"; echo "$self"; exit 1
fi

found=$(violations "$src")
if [[ -n "$found" ]]; then
  echo "FAIL: includes across the layers of lib/driver:"; echo "$found"; exit 1
fi
echo "lib/driver: $(find "$src/lib/driver" -name '*.h' -o -name '*.cc' | wc -l) files follow the layering"

// navi-gen: clips shard -> reasons shard (token, text, perception, action, reasoning, raw,
// backend, error, samples, token counts), one row per clip in the clips' order, from one of the
// Navigator backends of navi/registry.h: grounded (embedded, deterministic, from annotations),
// replay (released JSONL by sample token) or openai (any OpenAI-compatible chat completions
// server, cached and resumable).
//
// Failures of one clip (a missing image, a server error after the retries, a reply without the
// three sections, no record to replay) land in its error column; the shard is still written,
// atomically, with every row. --strict turns any such row into a failure of the run (nothing is
// written; completed replies stay in the cache). A run where no row got any text fails too.
#pragma once

#include "navi/options.h"
#include "navi/registry.h"
#include "util/status.h"

namespace navidrive::navi {

Status RunNaviGen(const NaviGenOptions& options, NaviGenStats* stats = nullptr);

}  // namespace navidrive::navi

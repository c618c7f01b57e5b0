#!/usr/bin/env python3
"""The ablation tables (markdown) from one eval-l2 report over every variant.

  ablations_table.py --report OUT/report/report.json --model NAME=OUT/NAME/model/config.json ... --out table.md

Table 3 analog: the prompt switches (reason / command / image) of the waypoint-target variants;
Table 2 analog: waypoint vs action targets with the same prompt; then the references (ego-MLP,
constant velocity). Every number is a mean over the scored val clips with its bootstrap 95 % CI
from eval-l2; "vs full" is eval-l2's paired bootstrap on the common clips (difference, CI, p).
The switches come from each model's config.json, not from the variant's name.
"""
import argparse
import json
import sys


def parse_args():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--report", required=True, help="eval-l2 report.json")
    p.add_argument("--model", action="append", default=[], metavar="NAME=CONFIG",
                   help="a variant's name (its eval-l2 --name) and its model config.json, in table order")
    p.add_argument("--full", default="full", help="the variant the others are compared with")
    p.add_argument("--out", required=True, help="markdown file to write")
    return p.parse_args()


def cell(metric):
    v, ci = metric.get("value"), metric.get("ci95")
    if v is None:
        return "—"
    return f"{v:.2f} [{ci[0]:.2f}, {ci[1]:.2f}]" if ci else f"{v:.2f}"


def tick(b):
    return "✓" if b else "–"


def main():
    a = parse_args()
    report = json.load(open(a.report))
    entries = report["models"]  # name -> entry (ordered: models, then baselines)
    configs = {}
    for spec in a.model:
        name, _, path = spec.partition("=")
        if not path:
            sys.exit(f"--model {spec}: expected NAME=CONFIG")
        if name not in entries:
            sys.exit(f"{a.report} has no model named {name}")
        configs[name] = json.load(open(path))
    paired = {}
    for p in report.get("paired_comparisons", []):
        paired[(p["a"]["name"], p["b"]["name"])] = (p["at_time.avg"], 1.0)
        paired[(p["b"]["name"], p["a"]["name"])] = (p["at_time.avg"], -1.0)

    def k_of(name):
        sel = entries[name]["selection"]
        return int(sel.rsplit("_", 1)[1]) if "_of_" in sel else 1

    def vs_full(name):
        if name == a.full or (name, a.full) not in paired:
            return ""
        c, sign = paired[(name, a.full)]
        if c.get("n_common_clips", 0) == 0:
            return "—"
        d, lo, hi = (sign * c["mean_diff_a_minus_b"], sign * c["ci95"][0], sign * c["ci95"][1])
        lo, hi = min(lo, hi), max(lo, hi)
        return f"{d:+.2f} [{lo:+.2f}, {hi:+.2f}], p={c['p_value_two_sided']:.2f}"

    def row(name, lead):
        o = entries[name]["overall"]
        single = entries.get(name + ".single", entries[name])["overall"]
        return (f"| {lead} | {name} | {k_of(name)} | {cell(o['at_time.l2_1s'])} | {cell(o['at_time.l2_2s'])} | "
                f"{cell(o['at_time.l2_3s'])} | {cell(o['at_time.avg'])} | {cell(single['at_time.avg'])} | "
                f"{cell(single['averaged.avg'])} | {vs_full(name)} | {o['n']} |")

    cols = ("| variant | K | L2 1 s | L2 2 s | L2 3 s | avg | single avg | single avg (averaged conv.) | "
            "avg vs full | n |")
    sep = "|---" * (cols.count("|") - 1 + 0) + "|"
    lm = [n for n in configs if configs[n]["model"]["kind"] != "mlp"]
    waypoints = [n for n in lm if configs[n]["prompt"]["target"] == "waypoints"]
    actions = [n for n in lm if configs[n]["prompt"]["target"] == "actions"]
    refs = [n for n in configs if n not in lm]
    n_val = report["inputs"]["clips"]["rows"]

    out = []
    out.append("Min-of-K at-time L2 in metres (the paper's convention: the best of K sampled candidates by "
               "ADE, L2 at exactly 1/2/3 s); `single` is candidate 0 (the greedy decode, or with `predict "
               "--samples` the consensus median), at-time and averaged over 0.5-T s. Brackets: bootstrap 95 % "
               "CIs over clips; `avg vs full`: paired bootstrap of the at-time avg difference with the full "
               "variant on the same clips.")
    out.append("")
    out.append(f"**The validation set is tiny ({n_val} clips): differences inside the CIs are noise.**")
    out.append("")
    def section(title, lead_cols):
        """A table's heading, header and separator; lead_cols: the names before the shared columns."""
        out.extend([f"### {title}", "", "| " + " | ".join(lead_cols) + " |" + cols[1:],
                    "|---" * len(lead_cols) + sep])

    section("Table 3 analog: Driver inputs (waypoint targets)", ["reason", "command", "image"])
    for n in waypoints:
        p = configs[n]["prompt"]
        out.append(row(n, f"{tick(p['reason'])} | {tick(p['command'])} | {tick(p['image'])}"))
    out.append("")
    section("Table 2 analog: waypoint vs action targets", ["target", "prompt"])
    pair_prompts = {(configs[n]["prompt"]["reason"], configs[n]["prompt"]["command"], configs[n]["prompt"]["image"])
                    for n in actions}
    for n in waypoints + actions:
        p = configs[n]["prompt"]
        key = (p["reason"], p["command"], p["image"])
        if key not in pair_prompts:
            continue
        what = "+".join(w for w, on in (("reason", key[0]), ("command", key[1]), ("image", key[2])) if on) or "ego only"
        out.append(row(n, f"{p['target']} | {what}"))
    out.append("")
    section("References", ["reference"])
    for n in refs:
        out.append(row(n, "ego-MLP" if configs[n]["model"]["kind"] == "mlp" else configs[n]["model"]["kind"]))
    for name, m in entries.items():
        if m["kind"] == "baseline":
            out.append(row(name, m["source"].split(":")[0]))
    with open(a.out, "w") as f:
        f.write("\n".join(out) + "\n")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""A constant-turn-rate planner: read clips as JSON lines (`shard cat clips.arrow`), write one
plan per clip in eval-l2 import's JSONL layout. Usage:
    shard cat clips.arrow | python3 examples/ctrv_planner.py > plans.jsonl
"""
import json
import math
import sys

for line in sys.stdin:
    clip = json.loads(line)
    v, w = clip["speed_mps"], clip["yaw_rate_rps"]
    x = y = yaw = 0.0
    plan = []
    for _ in range(12):  # 6 s at 2 Hz, in ten sub-steps each
        for _ in range(10):
            x += v * math.cos(yaw) * 0.05
            y += v * math.sin(yaw) * 0.05
            yaw += w * 0.05
        plan.append([round(x, 4), round(y, 4)])
    print(json.dumps({"token": clip["token"], "waypoints": plan}))

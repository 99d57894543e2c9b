// Replays staircase cases written by tests/js.rs through assets/staircase.js
// and prints the trajectories as JSON. Usage: node staircase_check.js ASSET_DIR CASES.json
"use strict";
const fs = require("fs");
const path = require("path");
const S = require(path.join(process.argv[2], "staircase.js"));
const cases = JSON.parse(fs.readFileSync(process.argv[3], "utf8"));
const out = cases.map((c) => {
  const s = new S.Session(c.config, c.clips, c.seed);
  const trials = [];
  let k = 0;
  for (;;) {
    const t = s.trial();
    if (t === null) break;
    // Answers: a fixed script, cycled; "o" picks the original, "x" the other side.
    const a = c.script[k % c.script.length];
    k += 1;
    const other = t.original === "left" ? "right" : "left";
    const r = s.answer(a === "o" ? t.original : other);
    trials.push([t.index, t.clip, t.level, t.original, r.correct, r.step.moved, r.step.reversal]);
  }
  return { trials, reversals: s.stairs.reversals, threshold: s.stairs.threshold(), finished: s.stairs.finished() };
});
const rng = new S.Rng(12345);
const draws = [];
for (let i = 0; i < 1000; i++) draws.push(rng.nextU32());
process.stdout.write(JSON.stringify({ cases: out, draws }));

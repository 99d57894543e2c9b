// The 2AFC staircase of the study, a line-by-line port of src/staircase.rs:
// integer levels, two correct in a row one step down, one wrong one step up,
// reversals at direction changes, threshold = mean of the last reversals.
// Runs in the page and under Node (module.exports) for the cross-check tests.
(function (root) {
  "use strict";

  // Mulberry32; Math.imul and >>> keep every step in 32-bit integers, so the
  // sequence equals the Rust one.
  function Rng(seed) {
    this.a = seed >>> 0;
  }
  Rng.prototype.nextU32 = function () {
    this.a = (this.a + 0x6d2b79f5) >>> 0;
    var a = this.a;
    var t = Math.imul(a ^ (a >>> 15), 1 | a);
    t = (t + Math.imul(t ^ (t >>> 7), 61 | t)) ^ t;
    return (t ^ (t >>> 14)) >>> 0;
  };

  function validate(c) {
    var ints = ["start_level", "floor_level", "ceiling_level", "down_after", "reversals", "average_last", "max_trials"];
    for (var i = 0; i < ints.length; i++) {
      var v = c[ints[i]];
      if (typeof v !== "number" || !Number.isInteger(v) || v < 0) throw new Error("staircase: bad " + ints[i]);
    }
    if (!(c.step > 0 && c.step * c.ceiling_level <= 1)) throw new Error("staircase: bad step");
    if (c.floor_level === 0 || c.floor_level > c.start_level || c.start_level > c.ceiling_level)
      throw new Error("staircase: need 1 <= floor_level <= start_level <= ceiling_level");
    if (c.down_after === 0 || c.average_last === 0 || c.reversals < c.average_last)
      throw new Error("staircase: need down_after >= 1 and reversals >= average_last >= 1");
    if (c.max_trials === 0 || c.max_trials > 100000) throw new Error("staircase: bad max_trials");
  }

  function Staircase(cfg) {
    validate(cfg);
    this.cfg = cfg;
    this.level = cfg.start_level;
    this.run = 0;
    this.lastMove = 0;
    this.trials = 0;
    this.reversals = [];
  }
  Staircase.prototype.finished = function () {
    return this.reversals.length >= this.cfg.reversals || this.trials >= this.cfg.max_trials;
  };
  Staircase.prototype.record = function (correct) {
    if (this.finished()) throw new Error("the staircase has finished");
    var c = this.cfg;
    var level = this.level;
    this.trials += 1;
    var dir = 0;
    if (correct) {
      this.run += 1;
      if (this.run >= c.down_after) {
        this.run = 0;
        dir = -1;
      }
    } else {
      this.run = 0;
      dir = 1;
    }
    var target = level;
    if (dir === -1) target = Math.max(level - 1, c.floor_level);
    else if (dir === 1) target = Math.min(level + 1, c.ceiling_level);
    var moved = 0;
    var reversal = false;
    if (target !== level) {
      moved = dir;
      if (this.lastMove !== 0 && this.lastMove !== dir) {
        reversal = true;
        this.reversals.push(level);
      }
      this.lastMove = dir;
      this.level = target;
    }
    return { level: level, moved: moved, reversal: reversal };
  };
  Staircase.prototype.thresholdLevel = function () {
    var k = this.cfg.average_last;
    if (this.reversals.length < k) return null;
    var sum = 0;
    for (var i = this.reversals.length - k; i < this.reversals.length; i++) sum += this.reversals[i];
    return sum / k;
  };
  Staircase.prototype.threshold = function () {
    var l = this.thresholdLevel();
    return l === null ? null : l * this.cfg.step;
  };

  function Session(cfg, clips, seed) {
    if (!(clips >= 1)) throw new Error("a study needs at least one clip");
    this.stairs = new Staircase(cfg);
    this.rng = new Rng(seed);
    this.clips = clips;
    this.current = null;
  }
  Session.prototype.trial = function () {
    if (this.stairs.finished()) return null;
    if (this.current === null) {
      var index = this.stairs.trials;
      var original = this.rng.nextU32() >>> 31 === 0 ? "left" : "right";
      this.current = { index: index, clip: index % this.clips, level: this.stairs.level, original: original };
    }
    return this.current;
  };
  Session.prototype.answer = function (chosen) {
    var t = this.trial();
    if (t === null) throw new Error("the session has finished");
    var correct = chosen === t.original;
    var step = this.stairs.record(correct);
    this.current = null;
    return { correct: correct, step: step };
  };

  var api = { Rng: Rng, Staircase: Staircase, Session: Session, validate: validate };
  if (typeof module !== "undefined" && module.exports) module.exports = api;
  else root.MocapStaircase = api;
})(typeof window !== "undefined" ? window : this);

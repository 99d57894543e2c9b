// The study page: decodes the original and every distorted level, then runs
// the staircase (staircase.js) trial by trial and offers the answers as a
// JSON download. Nothing is sent anywhere.
(function () {
  "use strict";
  var C = window.MocapCommon;
  var P = window.MocapPlayer;
  var S = window.MocapStaircase;
  var statusEl = document.getElementById("status");
  var api = (window.mocapStudy = { ready: false, error: null, results: null });

  function fail(e) {
    api.error = String(e && e.message ? e.message : e);
    statusEl.textContent = "error: " + api.error;
    document.body.dataset.ready = "error";
  }

  var data;
  try {
    data = C.readData();
  } catch (e) {
    fail(e);
    return;
  }
  document.getElementById("title").textContent = data.title;
  if (typeof DecompressionStream === "undefined") {
    fail("this browser lacks DecompressionStream (needs Chrome 80, Firefox 113, Safari 16.4 or later)");
    return;
  }

  var params = new URLSearchParams(window.location.search);
  var participantEl = document.getElementById("participant");
  var seedEl = document.getElementById("seed");
  var startBtn = document.getElementById("start");
  var leftBtn = document.getElementById("choose-left");
  var rightBtn = document.getElementById("choose-right");
  var progress = document.getElementById("progress");
  participantEl.value = params.get("participant") || "";
  if (params.has("seed")) {
    seedEl.value = params.get("seed");
  } else {
    var r = new Uint32Array(1);
    window.crypto.getRandomValues(r);
    seedEl.value = String(r[0]);
  }
  var minViewMs = params.has("min_view_ms") ? Math.max(0, Number(params.get("min_view_ms")) || 0) : 1000;

  var decoded = [];
  Promise.all(
    data.clips.map(function (c) {
      return C.unpackPositions(c.original, c.figure.points).then(function (q) {
        return Promise.all(
          c.levels.map(function (l) {
            return C.unpackDifference(l.pos, q).then(function (lq) {
              return [l.level, C.dequantize(lq, c.box)];
            });
          })
        ).then(function (levels) {
          var byLevel = {};
          levels.forEach(function (x) {
            byLevel[x[0]] = x[1];
          });
          return { clip: c, original: C.dequantize(q, c.box), levels: byLevel };
        });
      });
    })
  )
    .then(function (clips) {
      decoded = clips;
      startBtn.disabled = false;
      api.ready = true;
      statusEl.textContent = clips.length + " clips, levels " + data.config.floor_level + "–" + data.config.ceiling_level;
      document.body.dataset.ready = "1";
    })
    .catch(fail);

  var session = null,
    player = null,
    record = null,
    trialStart = 0,
    accepting = false,
    current = null;

  function view(d, pos) {
    return { label: "", frames: d.clip.frames, fps: d.clip.fps, figure: d.clip.figure, pos: pos };
  }

  function setAccepting(on) {
    accepting = on;
    leftBtn.disabled = !on;
    rightBtn.disabled = !on;
  }

  function next() {
    current = session.trial();
    if (current === null) {
      finish();
      return;
    }
    var d = decoded[current.clip];
    var distorted = d.levels[current.level];
    if (!distorted) {
      fail("level " + current.level + " is not in this study page");
      return;
    }
    var o = view(d, d.original),
      x = view(d, distorted);
    var pair = current.original === "left" ? [o, x] : [x, o];
    if (player === null) {
      player = new P.Player(document.getElementById("stage"), pair, { labels: false });
    } else {
      player.restart(pair);
    }
    progress.textContent = "trial " + (current.index + 1);
    document.body.dataset.trial = String(current.index);
    trialStart = performance.now();
    setAccepting(false);
    setTimeout(function () {
      setAccepting(true);
    }, minViewMs);
  }

  function answer(side) {
    if (!accepting || current === null) return;
    setAccepting(false);
    var rt = performance.now() - trialStart;
    var t = current;
    var res = session.answer(side);
    record.trials.push({
      index: t.index,
      clip: t.clip,
      level: t.level,
      t_l: t.level * data.config.step,
      original: t.original,
      chosen: side,
      correct: res.correct,
      response_ms: Math.round(rt),
    });
    next();
  }

  function finish() {
    var st = session.stairs;
    record.reversals = st.reversals.slice();
    record.threshold = st.threshold();
    record.finished = st.finished();
    record.ended = new Date().toISOString();
    api.results = record;
    document.getElementById("trial").hidden = true;
    document.getElementById("done").hidden = false;
    document.getElementById("summary").textContent =
      record.trials.length + " trials, " + record.reversals.length + " reversals" +
      (record.threshold === null ? "" : ", threshold t_L = " + record.threshold.toFixed(4));
    document.body.dataset.done = "1";
  }

  startBtn.addEventListener("click", function () {
    var seed = Number(seedEl.value);
    if (!Number.isInteger(seed) || seed < 0 || seed > 4294967295) {
      statusEl.textContent = "the seed must be an integer in 0..4294967295";
      return;
    }
    try {
      session = new S.Session(data.config, decoded.length, seed);
    } catch (e) {
      fail(e);
      return;
    }
    record = {
      format: data.format,
      version: data.version,
      study_id: data.study_id,
      clips: data.clips.map(function (c) {
        return c.name;
      }),
      participant: participantEl.value,
      seed: seed,
      config: data.config,
      trials: [],
      reversals: [],
      threshold: null,
      finished: false,
      started: new Date().toISOString(),
      ended: null,
    };
    document.getElementById("intro").hidden = true;
    document.getElementById("trial").hidden = false;
    next();
  });
  leftBtn.addEventListener("click", function () {
    answer("left");
  });
  rightBtn.addEventListener("click", function () {
    answer("right");
  });
  document.addEventListener("keydown", function (e) {
    if (session === null || e.target.tagName === "INPUT") return;
    if (e.key === "ArrowLeft") answer("left");
    else if (e.key === "ArrowRight") answer("right");
  });
  document.getElementById("download").addEventListener("click", function () {
    var blob = new Blob([JSON.stringify(record, null, 2) + "\n"], { type: "application/json" });
    var a = document.createElement("a");
    a.href = URL.createObjectURL(blob);
    var who = (record.participant || "anonymous").replace(/[^A-Za-z0-9_-]+/g, "_");
    a.download = "study-" + who + "-" + record.seed + ".json";
    document.body.appendChild(a);
    a.click();
    setTimeout(function () {
      URL.revokeObjectURL(a.href);
      a.remove();
    }, 1000);
  });
})();

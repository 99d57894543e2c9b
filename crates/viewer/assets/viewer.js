// The viewer page: decodes the embedded clips and errors, wires the player,
// the controls and the error-over-time plot with its cursor.
(function () {
  "use strict";
  var C = window.MocapCommon;
  var P = window.MocapPlayer;
  var statusEl = document.getElementById("status");
  var api = (window.mocapViewer = { ready: false, error: null });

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

  Promise.all(
    data.clips.map(function (c) {
      return C.unpackPositions(c.pos, c.figure.points).then(function (q) {
        return C.dequantize(q, data.box);
      });
    })
  )
    .then(function (positions) {
      var clips = data.clips.map(function (c, i) {
        return { label: c.label, frames: c.frames, fps: c.fps, figure: c.figure, pos: positions[i] };
      });
      var e = data.errors;
      var ep = e ? Promise.all([C.unpackU16(e.rot), C.unpackU16(e.pos)]) : Promise.resolve(null);
      return ep.then(function (raw) {
        setup(clips, raw ? errorsOf(e, raw, clips[1].figure) : null);
      });
    })
    .catch(fail);

  function errorsOf(e, raw, fig) {
    var n = e.frames * e.joints;
    var rot = new Float32Array(n),
      pos = new Float32Array(n);
    for (var i = 0; i < n; i++) {
      rot[i] = raw[0][i] * e.rot_unit;
      pos[i] = raw[1][i] * e.pos_unit;
    }
    var lower = new Float32Array(e.frames),
      upper = new Float32Array(e.frames),
      pmax = new Float32Array(e.frames);
    for (var j = 0; j < e.joints; j++) {
      var series = fig.lower[j] ? lower : upper;
      for (var f = 0; f < e.frames; f++) {
        var k = j * e.frames + f;
        if (rot[k] > series[f]) series[f] = rot[k];
        if (pos[k] > pmax[f]) pmax[f] = pos[k];
      }
    }
    return {
      frames: e.frames,
      joints: e.joints,
      rot: rot,
      pos: pos,
      thresholds: e.thresholds,
      t_l: e.t_l,
      t_u: e.t_u,
      maxLower: lower,
      maxUpper: upper,
      maxPos: pmax,
    };
  }

  function peak(a) {
    var m = 0;
    for (var i = 0; i < a.length; i++) if (a[i] > m) m = a[i];
    return m;
  }

  function setup(clips, errors) {
    var stage = document.getElementById("stage");
    var player = new P.Player(stage, clips, { layout: data.layout, errors: errors });
    var scrub = document.getElementById("scrub");
    var info = document.getElementById("frameinfo");
    var play = document.getElementById("play");
    var plot = document.getElementById("plot");
    var colorby = document.getElementById("colorby");
    scrub.max = String(player.frames - 1);
    document.getElementById("layout").value = player.layout;
    if (!errors) {
      colorby.value = "none";
      colorby.disabled = true;
    }

    var plotCtx = plot.getContext("2d");
    var base = document.createElement("canvas");
    base.width = plot.width;
    base.height = plot.height;
    var M = { l: 64, r: 64, t: 12, b: 30 };
    var pw = plot.width - M.l - M.r,
      ph = plot.height - M.t - M.b;
    var nFrames = errors ? errors.frames : player.frames;
    function xOf(f) {
      return M.l + (nFrames > 1 ? (f / (nFrames - 1)) * pw : 0);
    }

    function drawBase() {
      var g = base.getContext("2d");
      g.fillStyle = "#ffffff";
      g.fillRect(0, 0, base.width, base.height);
      g.font = "12px sans-serif";
      if (!errors) {
        g.fillStyle = "#555";
        g.fillText(clips.length > 1 ? "the skeletons differ: no error plot" : "one clip: no error plot", M.l, M.t + 20);
        return;
      }
      var rmax = Math.max(peak(errors.maxLower), peak(errors.maxUpper), errors.t_u) * 1.1 || 1;
      var pmax = peak(errors.maxPos) * 1.1 || 1;
      g.strokeStyle = "#ddd";
      g.fillStyle = "#444";
      g.lineWidth = 1;
      for (var k = 0; k <= 4; k++) {
        var y = M.t + ph - (k / 4) * ph;
        g.beginPath();
        g.moveTo(M.l, y + 0.5);
        g.lineTo(M.l + pw, y + 0.5);
        g.stroke();
        g.textAlign = "right";
        g.fillText(((rmax * k) / 4).toFixed(4), M.l - 4, y + 4);
        g.textAlign = "left";
        g.fillText(((pmax * k) / 4).toFixed(2) + " cm", M.l + pw + 4, y + 4);
      }
      var dur = (nFrames - 1) / player.fps;
      var stepS = Math.max(1, Math.ceil(dur / 10));
      g.textAlign = "center";
      for (var s = 0; s <= dur + 1e-9; s += stepS) {
        g.fillText(s + " s", xOf(s * player.fps), M.t + ph + 18);
      }
      function line(series, max, colour, width) {
        g.strokeStyle = colour;
        g.lineWidth = width;
        g.beginPath();
        for (var f = 0; f < series.length; f++) {
          var x = xOf(f),
            y = M.t + ph - (series[f] / max) * ph;
          if (f === 0) g.moveTo(x, y);
          else g.lineTo(x, y);
        }
        g.stroke();
      }
      function hline(v, colour) {
        var y = M.t + ph - (v / rmax) * ph;
        g.setLineDash([6, 4]);
        g.strokeStyle = colour;
        g.lineWidth = 1;
        g.beginPath();
        g.moveTo(M.l, y);
        g.lineTo(M.l + pw, y);
        g.stroke();
        g.setLineDash([]);
      }
      hline(errors.t_l, "#1f77b4");
      hline(errors.t_u, "#ff7f0e");
      line(errors.maxPos, pmax, "rgba(214,39,40,0.8)", 1);
      line(errors.maxUpper, rmax, "#ff7f0e", 1.5);
      line(errors.maxLower, rmax, "#1f77b4", 1.5);
      g.strokeStyle = "#888";
      g.strokeRect(M.l + 0.5, M.t + 0.5, pw, ph);
    }
    drawBase();
    if (errors) {
      document.getElementById("legend").innerHTML =
        '<span style="color:#1f77b4">━ max d lower body</span> · <span style="color:#ff7f0e">━ max d upper body</span> (left axis, dashed: t_L = ' +
        errors.t_l + ", t_U = " + errors.t_u +
        ') · <span style="color:#d62728">━ max position error</span> (right axis). Bones of the second clip: green = no error, red = at the threshold (rotation) or 2 cm (position).';
    }

    function drawPlot(f) {
      plotCtx.drawImage(base, 0, 0);
      var x = Math.round(xOf(Math.min(f, nFrames - 1))) + 0.5;
      plotCtx.strokeStyle = "#000";
      plotCtx.lineWidth = 1;
      plotCtx.beginPath();
      plotCtx.moveTo(x, M.t);
      plotCtx.lineTo(x, M.t + ph);
      plotCtx.stroke();
    }

    player.onFrame(function (f) {
      if (document.activeElement !== scrub || !player.playing) scrub.value = String(f);
      var t = (f / player.fps).toFixed(2);
      var txt = "frame " + f + " / " + (player.frames - 1) + " · " + t + " s";
      if (errors && f < errors.frames) {
        txt += " · d lower " + errors.maxLower[f].toFixed(4) + " upper " + errors.maxUpper[f].toFixed(4) + " · " + errors.maxPos[f].toFixed(2) + " cm";
      }
      info.textContent = txt;
      drawPlot(f);
    });

    function setPlaying(p) {
      player.playing = p;
      play.textContent = p ? "Pause" : "Play";
    }
    play.addEventListener("click", function () {
      setPlaying(!player.playing);
    });
    scrub.addEventListener("input", function () {
      setPlaying(false);
      player.setFrame(Number(scrub.value));
    });
    document.getElementById("speed").addEventListener("change", function (e) {
      player.speed = Number(e.target.value);
    });
    document.getElementById("layout").addEventListener("change", function (e) {
      player.layout = e.target.value;
      player.dirty = true;
      player.draw();
    });
    colorby.addEventListener("change", function (e) {
      player.colorBy = e.target.value;
      player.dirty = true;
      player.draw();
    });
    plot.addEventListener("click", function (e) {
      var r = plot.getBoundingClientRect();
      var x = ((e.clientX - r.left) * plot.width) / r.width;
      var f = Math.round(((x - M.l) / pw) * (nFrames - 1));
      setPlaying(false);
      player.setFrame(f);
    });
    document.addEventListener("keydown", function (e) {
      if (e.target === scrub || e.target.tagName === "SELECT") return;
      if (e.key === " ") {
        e.preventDefault();
        setPlaying(!player.playing);
      } else if (e.key === "ArrowRight" || e.key === "ArrowLeft") {
        setPlaying(false);
        player.setFrame(player.frame + (e.key === "ArrowRight" ? 1 : -1));
      }
    });

    player.dirty = true;
    player.setFrame(0);
    api.player = player;
    api.frames = player.frames;
    api.frame = function () {
      return player.frame;
    };
    api.setFrame = function (f) {
      setPlaying(false);
      player.setFrame(f);
    };
    api.hasErrors = !!errors;
    api.ready = true;
    statusEl.textContent = player.frames + " frames at " + Math.round(player.fps * 100) / 100 + " fps";
    document.body.dataset.ready = "1";
  }
})();

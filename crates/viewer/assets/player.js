// Skeleton playback on a 2D canvas: perspective projection, orbit camera,
// one or two clips side by side or overlaid, bones coloured by error.
(function (root) {
  "use strict";

  var NEUTRAL = "#cfd8dc";
  var SECOND = "#90caf9";

  function heat(r) {
    if (!(r >= 0)) r = 0;
    if (r > 1) r = 1;
    return "hsl(" + Math.round(120 * (1 - r)) + ",85%,50%)";
  }

  // clips: [{label, frames, fps, figure, pos: Float32Array (frames*points*3, cm)}]
  function Player(canvas, clips, opts) {
    opts = opts || {};
    this.canvas = canvas;
    this.ctx = canvas.getContext("2d");
    this.clips = clips;
    this.layout = opts.layout || "side";
    this.labels = opts.labels !== false;
    this.errors = opts.errors || null;
    this.colorBy = this.errors ? "rot" : "none";
    this.posScaleCm = opts.posScaleCm || 2;
    this.fps = clips[0].fps > 0 ? clips[0].fps : 30;
    this.frames = 0;
    for (var i = 0; i < clips.length; i++) this.frames = Math.max(this.frames, clips[i].frames);
    this.time = 0;
    this.frame = 0;
    this.playing = opts.playing !== false;
    this.speed = 1;
    this.yaw = 0.5;
    this.pitch = 0.3;
    this.listeners = [];
    this.last = null;
    this.dirty = true;
    this._measure();
    this._bindInput();
    var self = this;
    this._raf = function (ts) {
      self._tick(ts);
    };
    requestAnimationFrame(this._raf);
  }

  Player.prototype._measure = function () {
    // Floor and figure height from the first clip, over all frames.
    var c = this.clips[0];
    var p = c.pos;
    var ymin = Infinity,
      ymax = -Infinity;
    for (var i = 1; i < p.length; i += 3) {
      if (p[i] < ymin) ymin = p[i];
      if (p[i] > ymax) ymax = p[i];
    }
    if (!isFinite(ymin)) {
      ymin = 0;
      ymax = 100;
    }
    this.floorY = ymin;
    this.height = Math.max(ymax - ymin, 1);
    this.dist = this.height * 2.2;
  };

  Player.prototype.onFrame = function (cb) {
    this.listeners.push(cb);
  };

  Player.prototype.setFrame = function (f) {
    f = Math.max(0, Math.min(this.frames - 1, Math.floor(f)));
    this.time = f;
    this._show(f);
  };

  Player.prototype._show = function (f) {
    if (f !== this.frame || this.dirty) {
      this.frame = f;
      this.draw();
      for (var i = 0; i < this.listeners.length; i++) this.listeners[i](f);
    }
  };

  Player.prototype.restart = function (clips) {
    if (clips) {
      this.clips = clips;
      this.frames = 0;
      for (var i = 0; i < clips.length; i++) this.frames = Math.max(this.frames, clips[i].frames);
      this.fps = clips[0].fps > 0 ? clips[0].fps : 30;
      this._measure();
    }
    this.time = 0;
    this.dirty = true;
    this._show(0);
  };

  Player.prototype._tick = function (ts) {
    if (this.last !== null && this.playing && this.frames > 1) {
      var dt = Math.min((ts - this.last) / 1000, 0.25);
      this.time += dt * this.fps * this.speed;
      if (this.time >= this.frames) this.time = this.time % this.frames;
    }
    this.last = ts;
    this._show(Math.floor(this.time));
    requestAnimationFrame(this._raf);
  };

  Player.prototype._bindInput = function () {
    var self = this;
    var drag = null;
    this.canvas.addEventListener("pointerdown", function (e) {
      drag = { x: e.clientX, y: e.clientY };
      if (self.canvas.setPointerCapture) self.canvas.setPointerCapture(e.pointerId);
    });
    this.canvas.addEventListener("pointermove", function (e) {
      if (!drag) return;
      self.yaw += (e.clientX - drag.x) * 0.01;
      self.pitch = Math.max(-1.4, Math.min(1.4, self.pitch + (e.clientY - drag.y) * 0.01));
      drag = { x: e.clientX, y: e.clientY };
      self.dirty = true;
      self.draw();
    });
    var end = function () {
      drag = null;
    };
    this.canvas.addEventListener("pointerup", end);
    this.canvas.addEventListener("pointercancel", end);
    this.canvas.addEventListener(
      "wheel",
      function (e) {
        e.preventDefault();
        self.dist = Math.max(self.height * 0.5, Math.min(self.height * 30, self.dist * Math.exp(e.deltaY * 0.001)));
        self.dirty = true;
        self.draw();
      },
      { passive: false }
    );
  };

  Player.prototype._camera = function (vp, target) {
    var cy = Math.cos(this.yaw),
      sy = Math.sin(this.yaw),
      cp = Math.cos(this.pitch),
      sp = Math.sin(this.pitch);
    var f = vp.h / (2 * Math.tan(0.4));
    var dist = this.dist;
    var ox = vp.x + vp.w / 2,
      oy = vp.y + vp.h / 2;
    return function (x, y, z, out) {
      var dx = x - target[0],
        dy = y - target[1],
        dz = z - target[2];
      var x1 = cy * dx - sy * dz,
        z1 = sy * dx + cy * dz;
      var y2 = cp * dy - sp * z1,
        z2 = sp * dy + cp * z1;
      var depth = dist - z2;
      if (depth < 1) depth = 1;
      out[0] = ox + (f * x1) / depth;
      out[1] = oy - (f * y2) / depth;
      return out;
    };
  };

  Player.prototype._grid = function (ctx, proj, target) {
    var step = 50;
    var span = Math.ceil((this.height * 2) / step) * step;
    var gx = Math.round(target[0] / step) * step,
      gz = Math.round(target[2] / step) * step;
    var a = [0, 0],
      b = [0, 0];
    ctx.strokeStyle = "rgba(255,255,255,0.12)";
    ctx.lineWidth = 1;
    ctx.beginPath();
    for (var k = -span; k <= span; k += step) {
      proj(gx + k, this.floorY, gz - span, a);
      proj(gx + k, this.floorY, gz + span, b);
      ctx.moveTo(a[0], a[1]);
      ctx.lineTo(b[0], b[1]);
      proj(gx - span, this.floorY, gz + k, a);
      proj(gx + span, this.floorY, gz + k, b);
      ctx.moveTo(a[0], a[1]);
      ctx.lineTo(b[0], b[1]);
    }
    ctx.stroke();
  };

  Player.prototype._boneColour = function (ci, bone, f, base) {
    var e = this.errors;
    if (!e || ci !== 1 || this.colorBy === "none" || f >= e.frames) return base;
    var fig = this.clips[ci].figure;
    if (this.colorBy === "rot") {
      var j = bone[2];
      return heat(e.rot[j * e.frames + f] / e.thresholds[j]);
    }
    var to = bone[1];
    var jt = to < fig.joints.length ? to : fig.tip_of[to - fig.joints.length];
    return heat(e.pos[jt * e.frames + f] / this.posScaleCm);
  };

  Player.prototype._drawClip = function (ctx, ci, proj, f, base, alpha) {
    var c = this.clips[ci];
    var fig = c.figure;
    var ff = Math.min(f, c.frames - 1);
    var off = ff * fig.points * 3;
    var p = c.pos;
    var a = [0, 0],
      b = [0, 0];
    ctx.globalAlpha = alpha;
    ctx.lineCap = "round";
    ctx.lineWidth = 3;
    for (var i = 0; i < fig.bones.length; i++) {
      var bone = fig.bones[i];
      var s = off + bone[0] * 3,
        t = off + bone[1] * 3;
      proj(p[s], p[s + 1], p[s + 2], a);
      proj(p[t], p[t + 1], p[t + 2], b);
      ctx.strokeStyle = this._boneColour(ci, bone, ff, base);
      ctx.beginPath();
      ctx.moveTo(a[0], a[1]);
      ctx.lineTo(b[0], b[1]);
      ctx.stroke();
    }
    ctx.fillStyle = base;
    for (var k = 0; k < fig.joints.length; k++) {
      var q = off + k * 3;
      proj(p[q], p[q + 1], p[q + 2], a);
      ctx.beginPath();
      ctx.arc(a[0], a[1], 2.5, 0, 2 * Math.PI);
      ctx.fill();
    }
    ctx.globalAlpha = 1;
  };

  Player.prototype._target = function (ci, f) {
    var c = this.clips[ci];
    var ff = Math.min(f, c.frames - 1);
    var off = ff * c.figure.points * 3;
    return [c.pos[off], this.floorY + this.height * 0.5, c.pos[off + 2]];
  };

  Player.prototype.draw = function () {
    this.dirty = false;
    var ctx = this.ctx;
    var W = this.canvas.width,
      H = this.canvas.height;
    ctx.fillStyle = "#1b1f24";
    ctx.fillRect(0, 0, W, H);
    var f = this.frame;
    var n = this.clips.length;
    var side = this.layout === "side" && n > 1;
    var views = side ? n : 1;
    for (var v = 0; v < views; v++) {
      var vp = { x: (v * W) / views, y: 0, w: W / views, h: H };
      ctx.save();
      ctx.beginPath();
      ctx.rect(vp.x, vp.y, vp.w, vp.h);
      ctx.clip();
      var target = this._target(side ? v : 0, f);
      var proj = this._camera(vp, target);
      this._grid(ctx, proj, target);
      if (side) {
        this._drawClip(ctx, v, proj, f, v === 0 || this.errors === null ? NEUTRAL : SECOND, 1);
      } else {
        this._drawClip(ctx, 0, proj, f, NEUTRAL, n > 1 ? 0.45 : 1);
        for (var ci = 1; ci < n; ci++) this._drawClip(ctx, ci, proj, f, SECOND, 1);
      }
      if (this.labels) {
        ctx.fillStyle = "#eceff1";
        ctx.font = "14px sans-serif";
        var text = side ? this.clips[v].label : this.clips.map(function (c) { return c.label; }).join(" + ");
        ctx.fillText(text, vp.x + 10, 20);
      }
      ctx.restore();
      if (side && v > 0) {
        ctx.strokeStyle = "#37474f";
        ctx.beginPath();
        ctx.moveTo(vp.x + 0.5, 0);
        ctx.lineTo(vp.x + 0.5, H);
        ctx.stroke();
      }
    }
  };

  var api = { Player: Player, heat: heat };
  if (typeof module !== "undefined" && module.exports) module.exports = api;
  else root.MocapPlayer = api;
})(typeof window !== "undefined" ? window : this);

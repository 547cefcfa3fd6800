// Moves the arm drawn in the SVG: the frames (plan time in s, points in m) come from the JSON
// block; each view maps metres to pixels by its data-scale and data-origin-x/y. `#t=SECONDS` in
// the address shows that instant, paused; FROZEN_AT (set by `redplan animate --at`) does the same.
(function () {
  const data = JSON.parse(document.getElementById("frames").textContent);
  const svg = document.getElementById("animation");
  const duration = Number(svg.dataset.duration);
  const slowdown = Number(svg.dataset.slowdown);
  const dim = data.dim;
  const times = data.t;
  const perFrame = data.p[0].length / dim;
  const clock = document.getElementById("clock");
  const play = document.getElementById("play");
  const scrub = document.getElementById("scrub");
  const rate = document.getElementById("rate");
  const axis = { x: 0, y: 1, z: 2 };
  const views = Array.from(svg.querySelectorAll("g.view")).map(function (g) {
    return {
      a: axis[g.dataset.axes[0]],
      b: axis[g.dataset.axes[1]],
      s: Number(g.dataset.scale),
      ox: Number(g.dataset.originX),
      oy: Number(g.dataset.originY),
      arm: g.querySelector(".arm"),
      joints: Array.from(g.querySelectorAll(".joint")),
      hand: g.querySelector(".hand"),
      base: g.querySelector(".base"),
      trace: g.querySelector(".trace"),
    };
  });

  // The frame k with times[k - 1] <= t < times[k], clamped to 1..n-1.
  function segment(t) {
    let lo = 1, hi = times.length - 1;
    while (lo < hi) {
      const mid = (lo + hi) >> 1;
      if (times[mid] <= t) lo = mid + 1; else hi = mid;
    }
    return lo;
  }

  // The points at t (m), linear between frames, as [[x, y, z], ...].
  function pointsAt(t) {
    const k = segment(t);
    const t0 = times[k - 1], t1 = times[k];
    const w = t1 > t0 ? Math.min(1, Math.max(0, (t - t0) / (t1 - t0))) : 1;
    const a = data.p[k - 1], b = data.p[k];
    const out = [];
    for (let i = 0; i < perFrame; i++) {
      const p = [0, 0, 0];
      for (let c = 0; c < dim; c++) {
        const j = i * dim + c;
        p[c] = a[j] + w * (b[j] - a[j]);
      }
      out.push(p);
    }
    return out;
  }

  function hand(k) {
    const f = data.p[k], j = (perFrame - 1) * dim;
    return [f[j], f[j + 1], dim > 2 ? f[j + 2] : 0];
  }

  function px(v, p) {
    return [v.ox + v.s * p[v.a], v.oy - v.s * p[v.b]];
  }

  function fmt(p) {
    return p[0].toFixed(2) + "," + p[1].toFixed(2);
  }

  function clockText(t) {
    if (duration < 1) {
      return "t = " + (t * 1e3).toFixed(2) + " ms of " + (duration * 1e3).toFixed(2) + " ms";
    }
    return "t = " + t.toFixed(3) + " s of " + duration.toFixed(3) + " s";
  }

  let t = 0;

  function render(time) {
    t = Math.min(duration, Math.max(0, time));
    const now = pointsAt(t);
    // Frames at or before t, then the interpolated point.
    const k = segment(t);
    const past = times[k] <= t ? k + 1 : k;
    for (const v of views) {
      const pixels = now.map(function (p) { return px(v, p); });
      v.arm.setAttribute("points", pixels.map(fmt).join(" "));
      v.joints.forEach(function (c, i) {
        c.setAttribute("cx", pixels[i][0].toFixed(2));
        c.setAttribute("cy", pixels[i][1].toFixed(2));
      });
      const h = pixels[pixels.length - 1];
      v.hand.setAttribute("cx", h[0].toFixed(2));
      v.hand.setAttribute("cy", h[1].toFixed(2));
      v.base.setAttribute("x", (pixels[0][0] - 6).toFixed(2));
      v.base.setAttribute("y", (pixels[0][1] - 6).toFixed(2));
      const trace = [];
      for (let k = 0; k < past; k++) trace.push(fmt(px(v, hand(k))));
      trace.push(fmt(h));
      v.trace.setAttribute("points", trace.join(" "));
    }
    svg.dataset.t = String(t);
    clock.textContent = clockText(t);
    scrub.value = String(t);
  }

  let playing = false;
  let last = null;
  let timer = null;

  // A timer, not requestAnimationFrame, drives the clock: headless and hidden browsers may never
  // paint a frame, and the page must still play there.
  const FRAME_MS = 1000 / 60;

  function tick() {
    if (!playing) return;
    const now = performance.now();
    if (last !== null) {
      let next = t + (now - last) / 1000 / slowdown * Number(rate.value);
      // Loop, starting again from rest at the beginning.
      if (next > duration) next = 0;
      render(next);
    }
    last = now;
    timer = setTimeout(tick, FRAME_MS);
  }

  function setPlaying(on) {
    playing = on;
    play.textContent = on ? "Pause" : "Play";
    last = null;
    // One clock at a time: a pause and a play within a frame must not start a second one.
    clearTimeout(timer);
    if (on) timer = setTimeout(tick, 0);
  }

  // The instant asked for in the address (#t=SECONDS), or null.
  function hashTime() {
    const m = /(?:^#|&)t=([^&]*)/.exec(location.hash);
    if (!m) return null;
    const v = Number(decodeURIComponent(m[1]));
    return Number.isFinite(v) ? v : null;
  }

  function fromAddress() {
    const h = hashTime();
    if (h !== null) {
      setPlaying(false);
      render(h);
      return true;
    }
    return false;
  }

  play.addEventListener("click", function () {
    if (!playing && t >= duration) render(0);
    setPlaying(!playing);
  });
  scrub.addEventListener("input", function () {
    setPlaying(false);
    render(Number(scrub.value));
  });
  document.addEventListener("keydown", function (e) {
    if (e.key === " " && e.target === document.body) {
      e.preventDefault();
      play.click();
    }
  });
  window.addEventListener("hashchange", fromAddress);

  if (!fromAddress()) {
    if (FROZEN_AT !== null) {
      render(FROZEN_AT);
      setPlaying(false);
    } else {
      render(0);
      setPlaying(true);
    }
  }
})();

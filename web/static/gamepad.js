// Gamepad rate control on the operator view (W3C Gamepad API, standard mapping). Nothing moves unless
// the deadman (LB, standard button 4) is held: then the left stick drives the yaw (x) and pitch (y)
// rates, the right stick the depth (y) and roll (x) rates, each past a dead band and scaled to a share
// of the robot's pivot speed limits (the boot JSON's pivot_rate_max, the robot's own), and the right
// trigger (RT, standard button 7) sets the grip closure as far as it is pulled. Every 20 ms it posts
// {rate, dt_s} to the page's own route (its path + /rate; a changed grip to /grip), which its HttpOnly
// cookie reaches.
// A released deadman, a disconnected pad, a hidden tab or one without focus (read on every poll, not
// from blur events, which a page can miss or see stale), or a refused post (no lease, not in
// pivot mode) stops it: nothing is sent, the setpoint holds where it is, and driving again needs the
// deadman released and pressed anew.
// A 3D mouse (a SpaceMouse), which Chromium lists as a gamepad of no standard mapping with six axes
// (x, y, z, rx, ry, rz) and two buttons, drives it too: its left button (0) is the deadman; sliding
// the cap right (+x) is right on the screen, pulling it toward you (+y) down, pressing it (+z) deeper,
// twisting it (+rz) the roll. It has no trigger: the grip is left where it is.
"use strict";
(function () {
  const el = document.getElementById("pneuma-boot");
  const boot = el ? JSON.parse(el.textContent) : {};
  if (boot.view !== "operator" || !boot.pivot_rate_max) return;
  const base = window.location.pathname.replace(/\/+$/, "");
  const POLL_MS = 20;
  // per layout: the deadman button, the grip trigger (-1: none), and for each rate [axis, sign]
  // (stick right is screen right, as the arrow keys: right is -yaw, up is +pitch, up is deeper)
  const LAYOUTS = {
    gamepad: {
      deadman: 4, // standard mapping: LB
      grip: 7, // RT
      yaw: [0, -1],
      pitch: [1, -1],
      depth: [3, -1],
      roll: [2, 1],
    },
    "3D mouse": { deadman: 0, grip: -1, yaw: [0, -1], pitch: [1, -1], depth: [2, 1], roll: [5, 1] },
  };
  const GRIP_STEP = 0.02; // a closure change smaller than this is not sent
  const DT_MAX_S = boot.rate_dt_max_s || 0.1;
  const max = boot.pivot_rate_max;
  const stored = (k, d) => {
    const v = parseFloat(window.localStorage.getItem("pneuma." + k));
    return Number.isFinite(v) ? v : d;
  };
  const settings = { scale: stored("pad_scale", 0.5), deadband: stored("pad_deadband", 0.1) };
  const state = { armed: false, held: true, inflight: false, lastS: 0, why: "no gamepad", sent: 0 };
  const grip = { last: 0, inflight: false };

  function shaped(a) {
    // past the dead band, 0..1 again (no jump at its edge)
    const m = Math.abs(a || 0);
    const db = settings.deadband;
    return m <= db ? 0 : (Math.sign(a) * (m - db)) / (1 - db);
  }

  function pad() {
    const pads = navigator.getGamepads ? navigator.getGamepads() : [];
    for (const p of pads) if (p && p.connected) return p;
    return null;
  }

  function layout(p) {
    // six axes and at most three buttons, not the standard mapping: a 3D mouse; else a gamepad
    const mouse = p.mapping !== "standard" && p.axes.length >= 6 && p.buttons.length <= 3;
    return mouse ? "3D mouse" : "gamepad";
  }

  function trigger(p, L) {
    const b = L.grip >= 0 ? p.buttons[L.grip] : undefined;
    return b ? Math.min(1, Math.max(0, b.value || 0)) : 0;
  }

  function rate(p, L, name, top) {
    const [axis, sign] = L[name];
    return sign * settings.scale * top * shaped(p.axes[axis]);
  }

  function post(path, body) {
    return fetch(base + path, {
      method: "POST",
      headers: { "Content-Type": "application/json" },
      credentials: "same-origin",
      body: JSON.stringify(body),
    }).then((r) => {
      if (!r.ok) r.json().then((j) => stop("refused: " + j.detail), () => stop("refused " + r.status));
      return r.ok;
    });
  }

  function sendGrip(closure) {
    if (grip.inflight || Math.abs(closure - grip.last) < GRIP_STEP) return;
    grip.inflight = true;
    grip.last = closure;
    post("/grip", { closure })
      .catch((e) => stop("not sent: " + e))
      .finally(() => {
        grip.inflight = false;
      });
  }

  function stop(why) {
    state.armed = false;
    state.why = why;
  }

  function tick() {
    const now = performance.now() / 1000;
    const p = pad();
    const L = p ? LAYOUTS[layout(p)] : null;
    const held = !!(p && p.buttons[L.deadman] && p.buttons[L.deadman].pressed);
    // a fresh press: held at load, or by a pad that comes back, is not one
    const pressed = held && !state.held;
    state.held = p ? held : true;
    if (!p) return stop("no gamepad");
    if (document.visibilityState !== "visible") return stop("page hidden");
    if (!document.hasFocus()) return stop("window not focused");
    if (!held) return stop("deadman released");
    if (pressed) {
      state.armed = true;
      state.lastS = now - POLL_MS / 1000;
      state.why = "driving";
      grip.last = trigger(p, L); // pressing the deadman sends nothing by itself
    }
    if (state.armed) sendGrip(trigger(p, L)); // no trigger: always 0, never sent
    if (!state.armed || state.inflight) return;
    const body = {
      yaw_rad_s: rate(p, L, "yaw", max.yaw_rad_s),
      pitch_rad_s: rate(p, L, "pitch", max.pitch_rad_s),
      depth_m_s: rate(p, L, "depth", max.depth_m_s),
      roll_rad_s: rate(p, L, "roll", max.roll_rad_s),
    };
    const dt = Math.min(now - state.lastS, DT_MAX_S);
    state.lastS = now;
    if (!Object.values(body).some((v) => v !== 0)) return; // sticks at rest: the setpoint holds
    body.dt_s = dt;
    body.made_ms = performance.timeOrigin + performance.now(); // wall clock, ms: latency in view
    state.inflight = true;
    post("/rate", body)
      .then((ok) => {
        if (ok) state.sent += 1;
      })
      .catch((e) => stop("not sent: " + e))
      .finally(() => {
        state.inflight = false;
      });
  }

  // a small badge, bottom left over the scene: the pad's state and its two settings
  function badge() {
    const box = document.createElement("div");
    box.id = "pneuma-gamepad";
    Object.assign(box.style, {
      position: "fixed",
      left: "8px",
      bottom: "8px",
      zIndex: 1000,
      font: "12px sans-serif",
      background: "rgba(255,255,255,0.85)",
      padding: "4px 6px",
      borderRadius: "4px",
      width: "220px",
    });
    const line = document.createElement("div");
    line.id = "pneuma-gamepad-state";
    box.appendChild(line);
    for (const [key, label, lo, hi, step] of [
      ["scale", "speed (x limit)", 0.05, 1, 0.05],
      ["deadband", "dead band", 0, 0.5, 0.01],
    ]) {
      const row = document.createElement("label");
      row.style.display = "block";
      const input = document.createElement("input");
      Object.assign(input, { type: "range", min: lo, max: hi, step, value: settings[key] });
      input.setAttribute("aria-label", "gamepad " + label);
      input.style.width = "90px";
      const shown = document.createElement("span");
      const show = () => {
        shown.textContent = " " + label + " " + settings[key].toFixed(2);
      };
      input.addEventListener("input", () => {
        settings[key] = parseFloat(input.value);
        window.localStorage.setItem("pneuma.pad_" + key, String(settings[key]));
        show();
      });
      show();
      row.append(input, shown);
      box.appendChild(row);
    }
    document.body.appendChild(box);
    let last = "";
    setInterval(() => {
      const p = pad();
      const text = p
        ? layout(p) + " connected · deadman " + (state.held ? "held" : "released") + " · " + state.why
        : "no gamepad (LB is the deadman) or 3D mouse (its left button)";
      if (text !== last) line.textContent = last = text;
    }, 200);
  }

  window.PNEUMA_PAD = { state, settings };
  setInterval(tick, POLL_MS);
  if (document.body) badge();
  else window.addEventListener("DOMContentLoaded", badge);
})();

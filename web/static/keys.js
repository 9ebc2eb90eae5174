// Keyboard shortcuts on the operator view: Esc is the e-stop (any operator, lease or not); the arrow
// keys nudge the pivot target's yaw and pitch by 1 deg, PageUp/PageDown its depth by 2 mm, Shift x5.
// They post to the page's own routes (its path + /estop, /nudge), which its HttpOnly cookie reaches:
// the page never holds the token.
"use strict";
(function () {
  const el = document.getElementById("pneuma-boot");
  const boot = el ? JSON.parse(el.textContent) : {};
  window.PNEUMA = boot;
  if (boot.view !== "operator") return;
  const base = window.location.pathname.replace(/\/+$/, "");
  const headers = { "Content-Type": "application/json" };
  const DEG = Math.PI / 180;

  function typing(ev) {
    // an input, or a focused slider, keeps its own keys
    const t = ev.target;
    return (
      t &&
      (t.tagName === "INPUT" || t.tagName === "TEXTAREA" || t.isContentEditable || t.getAttribute("role") === "slider")
    );
  }

  function post(path, body) {
    return fetch(base + path, {
      method: "POST",
      headers,
      credentials: "same-origin",
      body: body ? JSON.stringify(body) : "{}",
    });
  }

  window.addEventListener(
    "keydown",
    (ev) => {
      if (ev.key === "Escape") {
        post("/estop");
        ev.preventDefault();
        return;
      }
      if (typing(ev)) return;
      const k = ev.shiftKey ? 5 : 1;
      const nudge = {
        ArrowLeft: { d_yaw_rad: k * DEG },
        ArrowRight: { d_yaw_rad: -k * DEG },
        ArrowUp: { d_pitch_rad: k * DEG },
        ArrowDown: { d_pitch_rad: -k * DEG },
        PageUp: { d_depth_m: k * 0.002 },
        PageDown: { d_depth_m: -k * 0.002 },
      }[ev.key];
      if (nudge) {
        // when it was made, wall clock in ms: the console shows input-to-applied latency
        post("/nudge", { ...nudge, made_ms: performance.timeOrigin + performance.now() });
        ev.preventDefault();
        ev.stopPropagation();
      }
    },
    true,
  );
})();

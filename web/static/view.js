// The scene drawn at full opacity on the console's pages (operator and monitor views). viser fades its
// canvas in from 5 % over the first five frames it draws once its lighting is loaded
// (HDRJPGEnvironment.tsx), and it draws only on demand: on a page where nothing asks for a frame the
// fade stops part way (43 % seen in Chromium), and the whole scene stays dimmed or washed out, which a
// projector makes worse. Past the fade's time, any canvas left part-transparent is made opaque.
"use strict";
(function () {
  const FADE_S = 3; // viser's fade takes five frames: well under this on any page that draws
  const start = performance.now();
  setInterval(() => {
    if (performance.now() - start < FADE_S * 1000) return;
    for (const c of document.querySelectorAll("canvas")) {
      if (c.style.opacity && c.style.opacity !== "1") c.style.opacity = "1";
    }
  }, 1000);
})();

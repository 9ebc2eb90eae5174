// The landing page: the robots the console bridges, with links to their operator and monitor views.
// Its token was exchanged for an HttpOnly cookie (scoped to /robots) when it was opened with
// ?token=: the page never holds it, and its links need none.
"use strict";
(function () {
  const message = document.getElementById("message");
  const table = document.getElementById("robots");
  const form = document.getElementById("token-form");
  const who = document.getElementById("who");

  form.addEventListener("submit", (ev) => {
    ev.preventDefault();
    const t = document.getElementById("token-input").value.trim();
    if (t) window.location.assign("/?token=" + encodeURIComponent(t)); // exchanged, dropped from the URL
  });

  function cell(row, text, cls) {
    const td = document.createElement("td");
    td.textContent = text;
    if (cls) td.className = cls;
    row.appendChild(td);
    return td;
  }

  function link(td, href, text) {
    const a = document.createElement("a");
    a.href = href;
    a.textContent = text;
    a.className = "view";
    td.appendChild(a);
  }

  async function refresh() {
    let resp;
    try {
      resp = await fetch("/robots", { credentials: "same-origin" });
    } catch (e) {
      message.textContent = "The console does not answer: " + e;
      return false;
    }
    if (resp.status === 401) {
      message.textContent = "This console needs an access token.";
      form.hidden = false;
      table.hidden = true;
      return false;
    }
    const listed = await resp.json();
    who.textContent = listed.who + " (" + listed.role + ")";
    const robots = listed.robots;
    const body = table.querySelector("tbody");
    body.replaceChildren();
    for (const r of robots) {
      const row = document.createElement("tr");
      cell(row, r.id);
      const age = r.age_s === null || r.age_s === undefined ? "never heard" : r.age_s.toFixed(1) + " s ago";
      cell(row, (r.online ? "live" : "stale") + " (" + age + ")", r.online ? "live" : "stale");
      cell(row, r.io || "-");
      cell(row, r.instrument || "-");
      cell(row, r.state || "-");
      cell(row, r.mode || "-");
      cell(row, r.lease.holder ? r.lease.holder + " (" + r.lease.via + ")" : "free");
      const views = cell(row, "");
      const base = "/robots/" + encodeURIComponent(r.id);
      if (listed.role === "operator") link(views, base + "/operator", "operator");
      link(views, base + "/monitor", "monitor");
      body.appendChild(row);
    }
    message.textContent = robots.length ? "" : "No robot found yet on Zenoh (start one with pneuma robot).";
    table.hidden = robots.length === 0;
    return true;
  }

  refresh().then((ok) => {
    if (ok) setInterval(refresh, 2000);
  });
})();

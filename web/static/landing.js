// The landing page: the robots the console bridges, with links to their operator and monitor views.
"use strict";
(function () {
  const params = new URLSearchParams(window.location.search);
  const token = params.get("token");
  const message = document.getElementById("message");
  const table = document.getElementById("robots");
  const form = document.getElementById("token-form");

  form.addEventListener("submit", (ev) => {
    ev.preventDefault();
    const t = document.getElementById("token-input").value.trim();
    if (t) window.location.search = "?token=" + encodeURIComponent(t);
  });

  if (!token) {
    message.textContent = "This console needs an access token.";
    form.hidden = false;
    return;
  }

  function cell(row, text, cls) {
    const td = document.createElement("td");
    td.textContent = text;
    if (cls) td.className = cls;
    row.appendChild(td);
    return td;
  }

  function link(td, href, text) {
    const a = document.createElement("a");
    a.href = href + "?token=" + encodeURIComponent(token);
    a.textContent = text;
    a.className = "view";
    td.appendChild(a);
  }

  async function refresh() {
    let resp;
    try {
      resp = await fetch("/api/robots", { headers: { Authorization: "Bearer " + token } });
    } catch (e) {
      message.textContent = "The console does not answer: " + e;
      return;
    }
    if (resp.status === 401) {
      message.textContent = "The token was refused (unknown or revoked).";
      form.hidden = false;
      table.hidden = true;
      return;
    }
    const robots = await resp.json();
    const body = table.querySelector("tbody");
    body.replaceChildren();
    for (const r of robots) {
      const row = document.createElement("tr");
      cell(row, r.id);
      cell(row, r.online ? "live" : "stale", r.online ? "live" : "stale");
      cell(row, r.io || "-");
      cell(row, r.instrument || "-");
      cell(row, r.state || "-");
      cell(row, r.mode || "-");
      cell(row, r.lease.holder ? r.lease.holder + " (" + r.lease.via + ")" : "free");
      const views = cell(row, "");
      link(views, "/robots/" + r.id + "/operator", "operator");
      link(views, "/robots/" + r.id + "/monitor", "monitor");
      body.appendChild(row);
    }
    message.textContent = robots.length ? "" : "No robot found yet on Zenoh (start one with pneuma robot).";
    table.hidden = robots.length === 0;
  }

  refresh();
  setInterval(refresh, 2000);
})();

// The index of every evaluated (planner, split, observation, scenario): filter and sort in place.
// Rows come from the page's <script id="rows"> JSON (written by cafe_ad/browse/site.py).
(function () {
  const rows = JSON.parse(document.getElementById("rows").textContent);
  const columns = ["planner", "split", "observation", "scenario_type", "token", "score", "status", "failing"];
  const selects = ["planner", "split", "observation", "scenario_type"];  // one drop-down filter each
  const tbody = document.querySelector("#runs tbody");
  const text = document.getElementById("filter");
  const count = document.getElementById("count");
  let sortKey = null, sortDir = 1;

  for (const key of selects) {
    const sel = document.getElementById("f-" + key);
    [...new Set(rows.map(r => r[key]))].sort().forEach(v => sel.add(new Option(v, v)));
    sel.addEventListener("change", render);
  }
  text.addEventListener("input", render);
  document.querySelectorAll("#runs th").forEach(th => th.addEventListener("click", () => {
    const key = th.dataset.key;
    sortDir = sortKey === key ? -sortDir : 1;
    sortKey = key;
    document.querySelectorAll("#runs th").forEach(h => h.className = h === th ? (sortDir > 0 ? "asc" : "desc") : "");
    render();
  }));

  function value(r, key) { return key === "failing" ? r.failing.length : r[key]; }
  function compare(a, b) {
    const x = value(a, sortKey), y = value(b, sortKey);
    if (x === y) return 0;
    if (x === null) return 1;  // missing scores last, whatever the direction
    if (y === null) return -1;
    return (x < y ? -1 : 1) * sortDir;
  }
  function keep(r) {
    for (const key of selects) {
      const v = document.getElementById("f-" + key).value;
      if (v && r[key] !== v) return false;
    }
    const words = text.value.toLowerCase().split(/\s+/).filter(Boolean);
    const hay = [r.planner, r.split, r.observation, r.scenario_type, r.token, r.log_name, r.status,
                 r.failing.join(" ")].join(" ").toLowerCase();
    return words.every(w => hay.includes(w));
  }
  function cell(tr, content, cls) {
    const td = tr.insertCell();
    if (content instanceof Node) td.appendChild(content); else td.textContent = content;
    if (cls) td.className = cls;
  }
  function render() {
    const shown = rows.filter(keep);
    if (sortKey) shown.sort(compare);
    tbody.replaceChildren();
    for (const r of shown) {
      const tr = tbody.insertRow();
      if (r.status !== "ok") tr.className = "failed";
      cell(tr, r.planner); cell(tr, r.split); cell(tr, r.observation); cell(tr, r.scenario_type);
      if (r.page) {
        const a = document.createElement("a");
        a.href = r.page + "#a=" + encodeURIComponent(r.planner);
        a.textContent = r.token;
        cell(tr, a);
      } else cell(tr, r.token);
      cell(tr, r.score === null ? "" : (100 * r.score).toFixed(1), "num" + (r.score !== null && r.score < 1 ? " bad" : ""));
      cell(tr, r.status);
      cell(tr, r.failing.join(", "));
    }
    count.textContent = shown.length + " of " + rows.length + " runs";
  }
  render();
})();

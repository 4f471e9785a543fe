// The landing page: pick a shipped layout and start a practice game against the greedy agent.
const select = document.getElementById("layout");
const error = document.getElementById("error");

async function load() {
  const layouts = await (await fetch("/api/demo/layouts")).json();
  for (const layout of layouts) {
    const option = document.createElement("option");
    option.value = layout.name;
    option.textContent = `${layout.name.replaceAll("_", " ")} (${layout.n_agents} chefs) — ${layout.description}`;
    select.append(option);
  }
}

document.getElementById("start").addEventListener("submit", async (event) => {
  event.preventDefault();
  const response = await fetch("/api/demo", { method: "POST", headers: { "Content-Type": "application/json" },
    body: JSON.stringify({ layout: select.value }) });
  if (!response.ok) { error.hidden = false; error.textContent = (await response.json()).detail; return; }
  const game = await response.json();
  const humans = game.seat_tokens.filter((t) => t);
  if (humans.length > 1) {
    const link = `${location.origin}/play?token=${encodeURIComponent(humans[1])}`;
    const anchor = document.getElementById("join-link");
    anchor.href = link; anchor.textContent = link;
    document.getElementById("join").hidden = false;
    window.open(`/play?token=${encodeURIComponent(humans[0])}`, "_blank");
  } else {
    location.href = `/play?token=${encodeURIComponent(humans[0])}`;
  }
});

const CONDITIONS = { "1h1a": "you and an AI partner", "2h1a": "you, another person and an AI partner" };

async function loadStudies() {
  const studies = await (await fetch("/api/study/open")).json();
  const list = document.getElementById("study-links");
  for (const study of studies) {
    for (const condition of study.conditions) {
      const item = document.createElement("li");
      const link = document.createElement("a");
      link.href = `/study?run=${study.run_id}&condition=${encodeURIComponent(condition)}`;
      link.textContent = `${study.name} study, ${condition}: ${CONDITIONS[condition] ?? condition}`;
      item.append(link);
      list.append(item);
    }
  }
  document.getElementById("studies").hidden = studies.length === 0;
}

load();
loadStudies();

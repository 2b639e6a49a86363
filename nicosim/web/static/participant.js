// The participant's page: the dialogue to tell, then NICO's response, then the rating.
//
// The page polls its server (the same origin, nothing else) for what the replay is doing:
// waiting for the next dialogue (shown as the text to tell), or asking about NICO's response
// (the transition video and the face). An answer is posted, and the page moves on only when
// the server says it is stored; one that could not be sent is sent again. body[data-ready]
// says what is on screen ("waiting", "question" once the response video is loaded, "done").
"use strict";

(() => {
  const base = location.pathname.replace(/\/+$/, "");
  const $ = (id) => document.getElementById(id);
  const buttons = ["yes", "no", "skip"].map((id) => $(id));
  let shown = null; // the id of the question on screen
  let sending = false;
  let timer = null;

  function show(section) {
    for (const id of ["waiting", "question", "done", "error"]) $(id).hidden = id !== section;
  }

  function progress(state) {
    $("progress").max = state.total;
    $("progress").value = state.done;
    $("progress-text").textContent = `${state.done} of ${state.total} rated`;
  }

  function render(state) {
    progress(state);
    if (state.status === "done") {
      show("done");
      $("summary").hidden = !state.summary;
      $("summary-link").href = `${base}/out/index.html`;
      document.body.dataset.ready = "done";
      return;
    }
    if (state.status === "question") {
      const q = state.question;
      if (shown === q.id) return;
      shown = q.id;
      $("q-header").textContent = q.header;
      $("q-text").textContent = `“${q.text}”`;
      $("status").textContent = "";
      for (const b of buttons) b.disabled = true;
      const video = $("video");
      document.body.dataset.ready = "";
      video.src = `${base}/video/${encodeURIComponent(q.id)}`;
      $("face").src = `${base}/face/${encodeURIComponent(q.id)}`;
      video.load();
      video.play().catch(() => {}); // muted: a browser lets it play
      show("question");
      return;
    }
    shown = null;
    const next = state.next;
    $("next-where").textContent = next ? `${next.phase} story, dialogue ${next.dialogue}` : "";
    $("next-text").textContent = next ? `“${next.text}”` : "NICO is getting ready…";
    $("next-how").textContent = next ? `Tell it to NICO as if you felt ${next.emotion}.` : "";
    show("waiting");
    document.body.dataset.ready = "waiting";
  }

  async function poll() {
    clearTimeout(timer);
    try {
      const r = await fetch(`${base}/state`, { cache: "no-store" });
      if (!r.ok) throw new Error(`the server answered ${r.status}`);
      const state = await r.json();
      render(state);
      if (state.status === "done") return;
    } catch (e) {
      $("error-text").textContent = `NICO cannot be reached (${e.message}); trying again…`;
      show("error");
    }
    timer = setTimeout(poll, 400);
  }

  $("video").addEventListener("loadeddata", () => {
    document.body.dataset.ready = "question";
  });
  $("video").addEventListener("ended", () => {
    if (!sending) for (const b of buttons) b.disabled = false;
  });

  async function answer(given) {
    if (!shown || sending) return;
    sending = true;
    for (const b of buttons) b.disabled = true;
    $("status").textContent = "Saving…";
    const payload = JSON.stringify({ question: shown, answer: given });
    const body = await window.postAnswer(`${base}/answer`, payload, $("status"));
    sending = false;
    if (body) {
      render(body);
      poll();
    }
  }

  for (const b of buttons) b.addEventListener("click", () => answer(b.id));
  poll();
})();

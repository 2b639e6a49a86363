// The annotator's page: one trial at a time, each rating saved before the next is shown.
//
// The page asks its server (the same origin, nothing else) for the annotator's state, plays
// the trial's recording, opens the two questions when it ends, and posts the answers with
// the response time (from the end of the recording to the answer). Only once the server says
// the rating is stored does the next trial appear; a rating that could not be sent is sent
// again (the server stores a repeated rating once). body[data-ready] says what is on screen
// ("trial" once the recording's first frame is shown, "done" at the end), for tests.
"use strict";

(() => {
  const base = location.pathname.replace(/\/+$/, "");
  const $ = (id) => document.getElementById(id);
  const video = $("video");
  let current = null; // the trial on screen
  let endedAt = null; // performance.now() when its recording ended
  let sending = false;

  function show(section) {
    for (const id of ["intro", "trial", "done", "error"]) $(id).hidden = id !== section;
  }

  function fail(message) {
    $("error-text").textContent = message;
    show("error");
  }

  function progress(state) {
    $("progress").max = state.total;
    $("progress").value = state.done;
    $("progress-text").textContent = `${state.done} of ${state.total} rated`;
  }

  function answers() {
    const form = $("form");
    const response = form.querySelector('input[name="response"]:checked');
    const emotion = form.querySelector('input[name="emotion"]:checked');
    return response && emotion ? { response: response.value, emotion: emotion.value } : null;
  }

  function setQuestions(open) {
    $("q-response").disabled = !open;
    $("q-emotion").disabled = !open;
    $("submit").disabled = !open || !answers() || sending;
  }

  function present(state, autoplay) {
    progress(state);
    if (!state.trial) {
      show("done");
      document.body.dataset.ready = "done";
      return;
    }
    current = state.trial;
    endedAt = null;
    document.body.dataset.ready = "";
    $("form").reset();
    setQuestions(false);
    $("status").textContent = "";
    $("hint").hidden = false;
    $("replay").hidden = true;
    const instruction = $("instruction");
    instruction.hidden = !current.instruction;
    instruction.textContent = current.instruction || "";
    video.src = `${base}/media/${current.position}`;
    video.load();
    show("trial");
    $("play").hidden = false;
    if (autoplay) video.play().catch(() => {}); // a browser may still want a click on Play
  }

  video.addEventListener("loadeddata", () => {
    document.body.dataset.ready = "trial";
  });
  video.addEventListener("playing", () => {
    $("play").hidden = true;
  });
  video.addEventListener("ended", () => {
    if (endedAt === null) endedAt = performance.now();
    $("hint").hidden = true;
    $("replay").hidden = false;
    setQuestions(true);
  });
  video.addEventListener("error", () => {
    $("status").textContent = "The recording could not be played: please reload the page.";
  });
  $("play").addEventListener("click", () => video.play());
  $("replay").addEventListener("click", () => {
    video.currentTime = 0;
    video.play();
  });
  $("form").addEventListener("change", () => setQuestions(endedAt !== null));

  async function send(payload) {
    sending = true;
    setQuestions(true);
    $("status").textContent = "Saving…";
    for (let attempt = 0; ; attempt++) {
      try {
        const r = await fetch(`${base}/rating`, {
          method: "POST",
          headers: { "Content-Type": "application/json" },
          body: JSON.stringify(payload),
          cache: "no-store",
        });
        const body = await r.json();
        if (r.ok || r.status === 409) {
          // 409: this trial already holds a rating (given in another tab): go on.
          sending = false;
          present(body, true);
          return;
        }
        if (r.status < 500) {
          sending = false;
          $("status").textContent = `Not saved: ${body.error}`;
          return;
        }
        throw new Error(body.error);
      } catch (e) {
        $("status").textContent = "Not saved yet: trying again…";
        await new Promise((ok) => setTimeout(ok, Math.min(500 * 2 ** attempt, 8000)));
      }
    }
  }

  $("form").addEventListener("submit", (event) => {
    event.preventDefault();
    const given = answers();
    if (!current || endedAt === null || !given || sending) return;
    const rt = Math.max(0, Math.round(performance.now() - endedAt));
    send({ position: current.position, response: given.response, emotion: given.emotion, rt_ms: rt });
  });

  async function start() {
    let state;
    try {
      const r = await fetch(`${base}/state`, { cache: "no-store" });
      if (!r.ok) throw new Error(`the server answered ${r.status}`);
      state = await r.json();
    } catch (e) {
      fail(`This study could not be loaded (${e.message}). Please reload the page.`);
      return;
    }
    progress(state);
    if (state.done === 0 && state.trial) {
      show("intro");
      document.body.dataset.ready = "intro";
      $("start").addEventListener("click", () => present(state, true), { once: true });
      return;
    }
    $("welcome-back").hidden = !state.trial;
    present(state, false);
  }

  start();
})();

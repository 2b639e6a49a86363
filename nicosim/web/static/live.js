// The live participant's page: the dialogue to tell, recorded with the camera and microphone,
// uploaded; then NICO's face, and the rating.
//
// While the person speaks, the recording so far is sent every half second as a preview (a
// head start for the face detection; the server keeps none of it); the whole recording is
// sent once it is stopped.
//
// The page polls its server (the same origin, nothing else) for what NICO wants: a recording
// of a dialogue ("record"), a rating of its face ("question"), nothing yet ("waiting"), or
// nothing more ("done"). A recording is kept in the page until the server says it is stored:
// an upload that was cut off or arrived damaged is sent again; one the server refuses (too
// short, no sound, no face) is explained and the person records again. body[data-ready] says
// what is on screen: "record" (camera on, ready to record), "recording", "uploading",
// "refused" (the server's reason shown), "camera-refused", "question" (the face loaded),
// "waiting", "done".
"use strict";

(() => {
  const base = location.pathname.replace(/\/+$/, "");
  const $ = (id) => document.getElementById(id);
  const buttons = ["yes", "no", "skip"].map((id) => $(id));
  const MIME = "video/webm;codecs=vp8,opus";
  let stream = null; // the camera and microphone, kept open between dialogues
  let recorder = null;
  let wanted = null; // the step whose recording NICO asks for
  let shown = null; // the question on screen
  let busy = false; // recording, uploading or answering: the poll does not redraw
  let timer = null;
  let clock = null;

  function show(section) {
    for (const id of ["waiting", "record", "question", "done", "error"]) {
      $(id).hidden = id !== section;
    }
  }
  const ready = (what) => { document.body.dataset.ready = what; };

  function progress(state) {
    $("progress").max = state.total;
    $("progress").value = state.done;
    $("progress-text").textContent = `${state.done} of ${state.total} rated`;
  }

  function render(state) {
    progress(state);
    if (state.status === "done") {
      stopCamera();
      show("done");
      $("summary").hidden = !state.summary;
      $("summary-link").href = `${base}/out/index.html`;
      ready("done");
      return;
    }
    if (state.status === "question") {
      const q = state.question;
      wanted = null;
      if (shown === q.id) return;
      shown = q.id;
      $("q-header").textContent = q.header;
      $("q-text").textContent = `“${q.text}”`;
      $("status").textContent = "";
      for (const b of buttons) b.disabled = true;
      ready("");
      $("face").src = `${base}/face/${encodeURIComponent(q.id)}`;
      show("question");
      return;
    }
    shown = null;
    if (state.status === "record") {
      const r = state.record;
      if (wanted === r.step) return;
      wanted = r.step;
      $("r-where").textContent = `${r.phase} story, dialogue ${r.dialogue}`;
      $("r-text").textContent = `“${r.text}”`;
      $("r-how").textContent =
        `Press Record, tell it to NICO as if you felt ${r.emotion}, then press Stop.`;
      $("r-status").textContent = "";
      $("clock").textContent = "";
      show("record");
      startCamera();
      return;
    }
    wanted = null;
    $("waiting-text").textContent = state.next ? "NICO is thinking…" : "NICO is getting ready…";
    show("waiting");
    ready("waiting");
  }

  async function startCamera() {
    $("camera-error").hidden = true;
    $("camera-retry").hidden = true;
    if (stream) {
      $("start").disabled = false;
      ready("record");
      return;
    }
    $("start").disabled = true;
    if (!navigator.mediaDevices || !window.MediaRecorder) {
      cameraError("This page cannot use a camera here: open it on this computer at its " +
        "127.0.0.1 address (a browser allows cameras only to secure pages).");
      return;
    }
    try {
      stream = await navigator.mediaDevices.getUserMedia({
        video: { width: { ideal: 640 }, height: { ideal: 480 }, frameRate: { ideal: 25 } },
        audio: true,
      });
    } catch (e) {
      const why = {
        NotAllowedError: "The camera or the microphone was refused. NICO needs both to " +
          "see and hear you: allow them for this page (the camera icon in the address " +
          "bar), then press Try again.",
        NotFoundError: "No camera or no microphone was found: connect both, then press " +
          "Try again.",
        NotReadableError: "The camera or the microphone is in use by another program: " +
          "close it, then press Try again.",
      }[e.name] || `The camera could not be started (${e.name}: ${e.message}).`;
      cameraError(why);
      return;
    }
    $("camera").srcObject = stream;
    $("start").disabled = false;
    ready("record");
  }

  function cameraError(message) {
    $("camera-error").textContent = message;
    $("camera-error").hidden = false;
    $("camera-retry").hidden = false;
    ready("camera-refused");
  }

  function stopCamera() {
    if (stream) for (const t of stream.getTracks()) t.stop();
    stream = null;
  }

  function startRecording() {
    if (!stream || recorder) return;
    const type = MediaRecorder.isTypeSupported(MIME) ? MIME : "video/webm";
    const chunks = [];
    const step = wanted;
    recorder = new MediaRecorder(stream, { mimeType: type });
    let previewing = false; // one preview at a time; a later one covers what it missed
    recorder.ondataavailable = (e) => {
      if (!e.data || !e.data.size) return;
      chunks.push(e.data);
      if (previewing || !recorder || recorder.state !== "recording") return; // not the last
      previewing = true;
      // The recording so far: NICO starts looking for the face while the person speaks.
      fetch(`${base}/recording/${step}/preview`, {
        method: "POST",
        headers: { "Content-Type": "video/webm" },
        body: new Blob(chunks, { type }),
        cache: "no-store",
      }).catch(() => {}).finally(() => { previewing = false; });
    };
    recorder.onstop = () => {
      recorder = null;
      clearInterval(clock);
      upload(step, new Blob(chunks, { type }));
    };
    busy = true;
    recorder.start(500);
    const t0 = Date.now();
    $("clock").textContent = "Recording… 0 s";
    clock = setInterval(() => {
      $("clock").textContent = `Recording… ${Math.floor((Date.now() - t0) / 1000)} s`;
    }, 250);
    $("start").disabled = true;
    $("stop").disabled = false;
    $("r-status").textContent = "";
    ready("recording");
  }

  function stopRecording() {
    if (!recorder) return;
    $("stop").disabled = true;
    recorder.stop();
  }

  async function sha256(bytes) {
    if (!crypto.subtle) return "";
    const d = new Uint8Array(await crypto.subtle.digest("SHA-256", bytes));
    return Array.from(d, (x) => x.toString(16).padStart(2, "0")).join("");
  }

  function refused(message) {
    busy = false;
    $("r-status").textContent = message;
    $("r-status").className = "error";
    $("clock").textContent = "";
    $("start").textContent = "Record again";
    $("start").disabled = !stream;
    ready("refused");
  }

  async function upload(step, blob) {
    ready("uploading");
    $("r-status").className = "";
    $("r-status").textContent = "Sending your recording to NICO…";
    const bytes = new Uint8Array(await blob.arrayBuffer());
    const digest = await sha256(bytes);
    for (let attempt = 0; ; attempt++) {
      let r = null;
      let body = {};
      try {
        r = await fetch(`${base}/recording/${step}`, {
          method: "POST",
          headers: { "Content-Type": "video/webm", "X-Recording-SHA256": digest },
          body: bytes,
          cache: "no-store",
        });
        body = await r.json().catch(() => ({}));
      } catch (e) {
        r = null; // the connection broke: the upload was cut off
      }
      if (r && (r.ok || r.status === 409)) {
        busy = false;
        $("start").textContent = "Record";
        $("clock").textContent = "";
        render(body);
        poll();
        return;
      }
      if (r && r.status !== 400 && r.status < 500) {
        refused(`Not kept: ${body.error || `the server answered ${r.status}`}`);
        return;
      }
      if (attempt >= 5) {
        refused("Your recording could not be sent (the connection keeps breaking); " +
          "check that NICO's program is running, then record again.");
        return;
      }
      $("r-status").textContent = r && body.error
        ? `${body.error}; sending it again…`
        : "The upload was cut off; sending your recording again…";
      await new Promise((ok) => setTimeout(ok, Math.min(500 * 2 ** attempt, 8000)));
    }
  }

  async function poll() {
    clearTimeout(timer);
    if (!busy) {
      try {
        const r = await fetch(`${base}/state`, { cache: "no-store" });
        if (!r.ok) throw new Error(`the server answered ${r.status}`);
        const state = await r.json();
        if (!busy) render(state);
        if (state.status === "done") return;
      } catch (e) {
        $("error-text").textContent = `NICO cannot be reached (${e.message}); trying again…`;
        show("error");
        wanted = null;
      }
    }
    timer = setTimeout(poll, 400);
  }

  $("face").addEventListener("load", () => {
    if (!busy) for (const b of buttons) b.disabled = false;
    ready("question");
  });

  async function answer(given) {
    if (!shown || busy) return;
    busy = true;
    for (const b of buttons) b.disabled = true;
    $("status").textContent = "Saving…";
    const payload = JSON.stringify({ question: shown, answer: given });
    const body = await window.postAnswer(`${base}/answer`, payload, $("status"));
    busy = false;
    if (body) {
      render(body);
      poll();
    }
  }

  for (const b of buttons) b.addEventListener("click", () => answer(b.id));
  $("start").addEventListener("click", startRecording);
  $("stop").addEventListener("click", stopRecording);
  $("camera-retry").addEventListener("click", startCamera);
  poll();
})();

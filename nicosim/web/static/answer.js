// One answer of the participant's pages (participant.js, live.js): posted until the server
// says it is stored. A 409 (already answered) moves on too; a network or server error is
// retried with a growing pause; any other refusal is shown with the server's message.
"use strict";

/** Post `payload` (JSON text) to `url`; the server's answer, or null if it refused it. */
window.postAnswer = async function postAnswer(url, payload, status) {
  for (let attempt = 0; ; attempt++) {
    try {
      const r = await fetch(url, {
        method: "POST",
        headers: { "Content-Type": "application/json" },
        body: payload,
        cache: "no-store",
      });
      const body = await r.json();
      if (r.ok || r.status === 409) return body;
      if (r.status < 500) {
        status.textContent = `Not saved: ${body.error}`;
        return null;
      }
      throw new Error(body.error);
    } catch (e) {
      status.textContent = "Not saved yet: trying again…";
      await new Promise((ok) => setTimeout(ok, Math.min(500 * 2 ** attempt, 8000)));
    }
  }
};

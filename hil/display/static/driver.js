// The driver's view: the circle of the driving warner's latest warning, painted by
// RlrwsCue.paint from the frame's own cue (the server sends no colour it did not get from the
// warning), the headline and advised action in words, the status and reason.
"use strict";

(() => {
  const canvas = document.getElementById("cue");
  const headline = document.getElementById("headline");
  const action = document.getElementById("action");
  const status = document.getElementById("status");
  let config = null;
  let warnings = 0;
  // what the page says while the driving warner gives no warning (its heartbeat's state)
  const WARNER_DOWN = {
    stopping: "warner stopped: no advice",
    silent: "warner silent (no heartbeat): no advice",
  };
  const warnerUp = (frame) => (frame.state === "ok" || frame.state === "degraded") && frame.ready !== false;

  const show = (frame) => {
    RlrwsCue.paint(canvas, frame.cue, config);
    headline.className = "headline kind-" + frame.kind;
    headline.textContent = frame.headline;
    action.textContent = frame.action;
    status.textContent =
      `${frame.algorithm}: ${frame.status}, u = ${frame.value.toFixed(1)}` +
      (frame.reason ? ` (${frame.reason})` : "") + ` · t = ${frame.t_s.toFixed(1)} s`;
    document.body.dataset.warnings = warnings;
    document.body.dataset.kind = frame.kind;
    document.body.dataset.warningT = frame.t_s;
  };

  const waiting = (text) => {
    RlrwsCue.paint(canvas, { color: config.no_color, diameter: 0 }, config);
    headline.className = "headline kind-waiting";
    headline.textContent = text;
    action.textContent = "";
    document.body.dataset.kind = "waiting";
  };

  const socket = RlrwsSocket.connect((frames) => {
    let latest = null;
    for (const frame of frames) {
      RlrwsSocket.common(frame, socket);
      if (frame.type === "hello") {
        config = frame.cue_config;
      } else if (frame.type === "reset") {
        latest = null;
        warnings = 0;
        waiting("waiting for the warner");
      } else if (frame.type === "warning" && frame.driving) {
        latest = frame;
        warnings += 1;
      } else if (frame.type === "node" && frame.name === "rlrws-warner" && !warnerUp(frame)) {
        latest = null;
        waiting(WARNER_DOWN[frame.state] || (frame.ready === false ? "warner starting: no advice" : `warner ${frame.state}: no advice`));
      }
    }
    if (latest !== null) {
      show(latest);
    }
  });
  RlrwsSocket.controls(socket);
})();

// The page's WebSocket to the display server (docs/display.md, "Protocol"): every message is
// {"frames": [...]}; a lost connection is said on the page and retried until the server is
// back (a restarted display, a restarted source), and the server then sends everything again.
"use strict";

const RlrwsSocket = {
  /**
   * @param {function(Array<Object>): void} onFrames called with each batch of frames
   * @returns {{send: function(Object): void}}
   */
  connect(onFrames) {
    const conn = document.getElementById("conn");
    let ws = null;
    let delayMs = 250;
    const say = (cls, text) => {
      conn.className = "conn " + cls;
      conn.textContent = text;
    };
    const open = () => {
      ws = new WebSocket(`ws://${location.host}/ws`);
      ws.onopen = () => {
        delayMs = 250;
        say("conn-open", "connected");
        document.body.dataset.connected = "true";
      };
      ws.onmessage = (event) => onFrames(JSON.parse(event.data).frames);
      ws.onclose = () => {
        document.body.dataset.connected = "false";
        say("conn-lost", "display server lost: reconnecting…");
        setTimeout(open, delayMs);
        delayMs = Math.min(delayMs * 2, 4000);
      };
    };
    open();
    return {
      send(message) {
        if (ws !== null && ws.readyState === WebSocket.OPEN) {
          ws.send(JSON.stringify(message));
        }
      },
    };
  },

  /** The run line and a replay's controls, shared by both pages. */
  common(frame, socket) {
    const run = document.getElementById("run");
    if (frame.type === "hello") {
      run.className = "run";
      run.textContent = `${frame.source}: ${frame.label}`;
      const seek = document.getElementById("seek");
      if (seek !== null) {
        seek.min = frame.start_s;
        seek.max = frame.end_s;
      }
    } else if (frame.type === "run") {
      run.className = "run run-" + frame.state;
      run.textContent = frame.text;
      document.body.dataset.run = frame.state;
    } else if (frame.type === "clock") {
      const seek = document.getElementById("seek");
      if (seek !== null && !seek.matches(":active")) {
        seek.value = frame.t_s;
      }
      const clock = document.getElementById("clock");
      if (clock !== null) {
        clock.textContent = `t = ${frame.t_s.toFixed(1)} s of ${frame.end_s.toFixed(1)} s`;
      }
      const speed = document.getElementById("speed");
      if (speed !== null && document.activeElement !== speed) {
        speed.value = String(frame.speed);
      }
      const play = document.getElementById("play");
      if (play !== null) {
        play.textContent = frame.paused ? "play" : "pause";
      }
      document.body.dataset.t = frame.t_s;
      document.body.dataset.paused = frame.paused;
    } else if (frame.type === "error") {
      run.className = "run run-ended";
      run.textContent = frame.text;
    }
  },

  /** Wire a replay's controls (absent on a live run's page) to `socket`. */
  controls(socket) {
    const play = document.getElementById("play");
    if (play === null) {
      return;
    }
    play.onclick = () =>
      socket.send({ action: play.textContent === "pause" ? "pause" : "play" });
    document.getElementById("speed").onchange = (e) =>
      socket.send({ action: "speed", value: Number(e.target.value) });
    document.getElementById("seek").onchange = (e) =>
      socket.send({ action: "seek", t_s: Number(e.target.value) });
  },
};

// The rig's view: the space-time diagram (time across, the ego's distance to the stop bar up;
// the bar drawn in the signal's colour at each moment, SUMO's ego and lead), and the panel of
// the latest values: speed, acceleration, the warners (the driving one and its shadows, each
// circle painted by RlrwsCue.paint from its own warning), SPaT, link statistics and faults.
"use strict";

(() => {
  const WINDOW_S = 60; // the diagram shows the last minute
  const SIGNAL_RGB = { R: "rgb(220, 30, 30)", Y: "rgb(255, 204, 0)", G: "rgb(0, 170, 68)" };
  const canvas = document.getElementById("diagram");
  const ctx = canvas.getContext("2d");
  const $ = (id) => document.getElementById(id);
  let config = null;
  let truth = [];   // {t, ego, lead}
  let signal = [];  // {t, state}
  let warnerCards = {};
  let dirty = true;

  const fmt = (v, digits, unit) => (v === null || v === undefined ? "–" : `${v.toFixed(digits)} ${unit}`);

  const reset = () => {
    truth = [];
    signal = [];
    warnerCards = {};
    $("warners").textContent = "";
    $("nodes").textContent = "";
    dirty = true;
  };

  const warnerCard = (frame) => {
    let card = warnerCards[frame.publisher];
    if (card === undefined) {
      const box = document.createElement("div");
      box.className = "warner" + (frame.driving ? " driving" : "");
      const cue = document.createElement("canvas");
      cue.width = 80;
      cue.height = 80;
      const label = document.createElement("div");
      box.append(cue, label);
      if (frame.driving) {
        $("warners").prepend(box);
      } else {
        $("warners").append(box);
      }
      card = warnerCards[frame.publisher] = { cue, label };
    }
    RlrwsCue.paint(card.cue, frame.cue, config);
    card.label.textContent =
      `${frame.publisher}${frame.driving ? " (driving)" : " (shadow)"}: ` +
      `${frame.kind}, u = ${frame.value.toFixed(1)}`;
  };

  const nodeLine = (frame) => {
    let li = document.getElementById("node-" + frame.name);
    if (li === null) {
      li = document.createElement("li");
      li.id = "node-" + frame.name;
      $("nodes").append(li);
    }
    li.className = "node-" + frame.state;
    li.textContent = `${frame.name}: ${frame.state}${frame.ready === false ? " (not ready)" : ""}` +
      (frame.reason ? ` (${frame.reason})` : "");
  };

  const handle = (frame) => {
    switch (frame.type) {
      case "hello": config = frame.cue_config; break;
      case "reset": reset(); break;
      case "truth":
        truth.push({ t: frame.t_s, ego: frame.ego, lead: frame.lead });
        $("t").textContent = fmt(frame.t_s, 1, "s");
        $("x").textContent = frame.ego ? fmt(frame.ego.x_m, 1, "m to the bar") : "no ego";
        $("v").textContent = frame.ego ? fmt(frame.ego.v_mps, 1, "m/s") : "–";
        $("a").textContent = frame.ego ? fmt(frame.ego.a_mps2, 2, "m/s²") : "–";
        $("lead").textContent = frame.lead ? `${fmt(frame.lead.gap_m, 1, "m")} ahead, ${fmt(frame.lead.v_mps, 1, "m/s")}` : "none";
        dirty = true;
        break;
      case "signal":
        signal.push({ t: frame.t_s, state: frame.state });
        $("signal").textContent = frame.state === null ? "–" : `${frame.state} until ${fmt(frame.end_s, 1, "s")}`;
        break;
      case "spat":
        $("spat").textContent = frame.phase === null ? "no timing for the ego's group" : frame.phase + (frame.no_green ? " (no green: " + frame.no_green + ")" : "");
        $("countdown").textContent = fmt(frame.countdown_s, 1, "s");
        break;
      case "warning": warnerCard(frame); break;
      case "link":
        $("spat-age").textContent = fmt(frame.spat_age_s, 2, "s");
        $("drops").textContent = Object.keys(frame.drops).length === 0 ? "none" :
          Object.entries(frame.drops).map(([k, n]) => `${k}: ${n}`).join(", ");
        $("faults").textContent = "";
        for (const name of frame.faults.length ? frame.faults : ["none"]) {
          const li = document.createElement("li");
          li.textContent = name;
          $("faults").append(li);
        }
        break;
      case "node": nodeLine(frame); break;
      default: break;
    }
  };

  const draw = () => {
    if (dirty) {
      dirty = false;
      const w = canvas.width, h = canvas.height, left = 60, bottom = 30, top = 10, right = 10;
      ctx.clearRect(0, 0, w, h);
      const tEnd = truth.length ? truth[truth.length - 1].t : 0;
      const tStart = Math.max(truth.length ? truth[0].t : 0, tEnd - WINDOW_S);
      const shown = truth.filter((p) => p.t >= tStart);
      let xMin = -50;
      for (const p of shown) {
        if (p.ego && p.ego.x_m !== null) xMin = Math.min(xMin, p.ego.x_m);
      }
      xMin = Math.floor(xMin / 50) * 50;
      const xMax = 50;
      const px = (t) => left + ((t - tStart) / WINDOW_S) * (w - left - right);
      const py = (x) => top + ((xMax - x) / (xMax - xMin)) * (h - top - bottom);
      ctx.strokeStyle = "rgb(60, 60, 60)";
      ctx.fillStyle = "rgb(160, 160, 160)";
      ctx.font = "12px sans-serif";
      ctx.lineWidth = 1;
      for (let x = xMin; x <= xMax; x += 50) {
        ctx.beginPath(); ctx.moveTo(left, py(x)); ctx.lineTo(w - right, py(x)); ctx.stroke();
        ctx.fillText(`${x} m`, 4, py(x) + 4);
      }
      for (let t = Math.ceil(tStart / 10) * 10; t <= tEnd; t += 10) {
        ctx.beginPath(); ctx.moveTo(px(t), top); ctx.lineTo(px(t), h - bottom); ctx.stroke();
        ctx.fillText(`${t} s`, px(t) - 10, h - 10);
      }
      // the stop bar, in the signal's colour from each state's start to the next
      ctx.lineWidth = 6;
      for (let i = 0; i < signal.length; i++) {
        const a = Math.max(signal[i].t, tStart), b = i + 1 < signal.length ? signal[i + 1].t : tEnd;
        if (b < tStart) continue;
        ctx.strokeStyle = SIGNAL_RGB[signal[i].state] || "rgb(128, 128, 128)";
        ctx.beginPath(); ctx.moveTo(px(a), py(0)); ctx.lineTo(px(b), py(0)); ctx.stroke();
      }
      const line = (pick, colour) => {
        ctx.strokeStyle = colour;
        ctx.lineWidth = 2;
        ctx.beginPath();
        let pen = false;
        for (const p of shown) {
          const x = pick(p);
          if (x === null || x === undefined) { pen = false; continue; }
          if (pen) ctx.lineTo(px(p.t), py(x)); else ctx.moveTo(px(p.t), py(x));
          pen = true;
        }
        ctx.stroke();
      };
      line((p) => (p.lead ? p.lead.x_m : null), "rgb(200, 200, 200)");
      line((p) => (p.ego ? p.ego.x_m : null), "rgb(90, 160, 255)");
    }
    requestAnimationFrame(draw);
  };

  const socket = RlrwsSocket.connect((frames) => {
    for (const frame of frames) {
      RlrwsSocket.common(frame, socket);
      handle(frame);
    }
    document.body.dataset.truth = truth.length;
  });
  RlrwsSocket.controls(socket);
  requestAnimationFrame(draw);
})();

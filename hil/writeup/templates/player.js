// The reports' player of a run's recorded warnings (hil.writeup.player): a slider steps
// through the warnings; at each, the driver's cue is painted by RlrwsCue.paint (cue.js) from
// the warning's own colour and diameter, its time, value, status, reason and advice are shown
// in words, and a cursor marks its time on the space-time drawing (the ego's and the lead's
// tracks, the stop bar in the signal's colours). Everything it shows is in the page's data:
// it decides nothing, and works from the file alone.
"use strict";

const RlrwsPlayer = {
  /** Largest circle of the cue, in canvas pixels, is the canvas's shorter side. */
  MARGIN: { left: 44, right: 8, top: 8, bottom: 22 },

  /**
   * Make one player section work.
   * @param {HTMLElement} root the section (class "player")
   * @param {object} data the run's player.json
   * @param {{cue: object, signal: Object<string, string>, ego: string, lead: string,
   *          beyond_m: number}} config hil.writeup.pages.player_config()
   */
  mount(root, data, config) {
    const w = data.warnings;
    const slider = root.querySelector("input.slider");
    const play = root.querySelector("button.play");
    const cue = root.querySelector("canvas.cue");
    const plot = root.querySelector("canvas.space-time");
    const field = (name) => root.querySelector(`[data-field="${name}"]`);
    const frame = RlrwsPlayer.frame(data, config.beyond_m);
    let timer = null;
    const show = (i) => {
      RlrwsCue.paint(cue, { color: w.color[i], diameter: w.diameter[i] }, config.cue);
      field("t").textContent = `${w.t_s[i].toFixed(1)} s`;
      field("value").textContent = w.value[i].toFixed(1);
      field("color").textContent = w.color[i];
      field("status").textContent = w.status[i];
      field("flag").textContent = data.texts[w.flag[i]];
      field("advice").textContent = data.texts[w.advice[i]];
      field("reason").textContent = data.texts[w.reason[i]];
      const k = RlrwsPlayer.sampleAt(data.track.t_s, w.t_s[i]);
      field("ego").textContent =
        `${data.track.x_m[k].toFixed(1)} m to the bar, ${data.track.v_mps[k].toFixed(1)} m/s`;
      RlrwsPlayer.draw(plot, data, config, frame, w.t_s[i], k);
    };
    slider.addEventListener("input", () => show(Number(slider.value)));
    play.addEventListener("click", () => {
      if (timer !== null) {
        clearInterval(timer);
        timer = null;
        play.textContent = "play";
        return;
      }
      play.textContent = "pause";
      timer = setInterval(() => {
        const next = (Number(slider.value) + 1) % w.t_s.length;
        slider.value = String(next);
        show(next);
      }, 250);
    });
    show(Number(slider.value));
  },

  /** Index of the last track sample at or before t_s (the first if none is). */
  sampleAt(times, t_s) {
    let k = 0;
    while (k + 1 < times.length && times[k + 1] <= t_s + 1e-6) k += 1;
    return k;
  },

  /** The drawing's axes: time across, position to the bar up (as the run's figure, with
   * beyond_m of road past the bar). */
  frame(data, beyond_m) {
    const t = data.track.t_s.concat(data.warnings.t_s);
    const x = data.track.x_m;
    return {
      t0: Math.min(...t),
      t1: Math.max(...t),
      x0: Math.min(...x) - 20,
      x1: Math.max(Math.max(...x), 0) + beyond_m,
    };
  },

  draw(canvas, data, config, f, t_s, k) {
    const m = RlrwsPlayer.MARGIN;
    const ctx = canvas.getContext("2d");
    const width = canvas.width - m.left - m.right;
    const height = canvas.height - m.top - m.bottom;
    const px = (t) => m.left + ((t - f.t0) / (f.t1 - f.t0 || 1)) * width;
    const py = (x) => m.top + (1 - (x - f.x0) / (f.x1 - f.x0 || 1)) * height;
    ctx.clearRect(0, 0, canvas.width, canvas.height);
    ctx.strokeStyle = "rgb(153, 153, 153)";
    ctx.lineWidth = 1;
    ctx.strokeRect(m.left, m.top, width, height);
    ctx.fillStyle = "rgb(34, 34, 34)";
    ctx.font = "11px sans-serif";
    ctx.fillText(`${f.t0.toFixed(0)} s`, m.left, canvas.height - 6);
    ctx.fillText(`${f.t1.toFixed(0)} s`, m.left + width - 24, canvas.height - 6);
    ctx.fillText("bar", 4, py(0) + 4);
    ctx.fillText(`${f.x0.toFixed(0)} m`, 4, m.top + height);
    ctx.save();
    ctx.beginPath();
    ctx.rect(m.left, m.top, width, height);
    ctx.clip();
    ctx.lineWidth = 6;
    for (const [start, end, state] of data.signal) {
      ctx.strokeStyle = config.signal[state];
      ctx.beginPath();
      ctx.moveTo(px(start), py(0));
      ctx.lineTo(px(end), py(0));
      ctx.stroke();
    }
    const line = (xs, color, dash) => {
      ctx.strokeStyle = color;
      ctx.lineWidth = 1.5;
      ctx.setLineDash(dash);
      ctx.beginPath();
      let pen = false;
      data.track.t_s.forEach((t, i) => {
        if (xs[i] === null || xs[i] === undefined) {
          pen = false;
          return;
        }
        if (pen) ctx.lineTo(px(t), py(xs[i]));
        else ctx.moveTo(px(t), py(xs[i]));
        pen = true;
      });
      ctx.stroke();
      ctx.setLineDash([]);
    };
    line(data.track.lead_x_m, config.lead, [5, 4]);
    line(data.track.x_m, config.ego, []);
    ctx.strokeStyle = "rgb(85, 85, 85)";
    ctx.lineWidth = 1;
    ctx.beginPath();
    ctx.moveTo(px(t_s), m.top);
    ctx.lineTo(px(t_s), m.top + height);
    ctx.stroke();
    ctx.fillStyle = config.ego;
    ctx.beginPath();
    ctx.arc(px(data.track.t_s[k]), py(data.track.x_m[k]), 4, 0, 2 * Math.PI);
    ctx.fill();
    ctx.restore();
  },
};

document.addEventListener("DOMContentLoaded", () => {
  const config = JSON.parse(document.getElementById("rlrws-player-config").textContent);
  for (const root of document.querySelectorAll("section.player[data-player]")) {
    const data = JSON.parse(root.querySelector("script.player-data").textContent);
    RlrwsPlayer.mount(root, data, config);
  }
});

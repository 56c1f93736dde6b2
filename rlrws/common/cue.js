// Paints the driver's cue (the paper's Section 3.3): a filled circle in the warning's colour
// whose diameter is the warning's own fraction of the largest circle. Colour and diameter
// come from the warning message (rlrws.common.display.warning_cue, in the warner); this file
// only paints them, with the palette of rlrws.common.display.CUE_RGB (cue_js_config), so a
// value means the same thing on every display. A warning without advice (colour "none":
// no SPaT, past the bar, stale or invalid inputs) paints no circle at all, only a dashed
// outline, so nobody can take it for a green.
"use strict";

const RlrwsCue = {
  /**
   * Paint one cue centred in a canvas.
   * @param {HTMLCanvasElement} canvas the display; the largest circle fills its shorter side
   * @param {{color: string, diameter: number}} cue the warning's colour and diameter (0..1]
   * @param {{rgb: Object<string, string>, no_color: string}} config cue_js_config()
   */
  paint(canvas, cue, config) {
    const ctx = canvas.getContext("2d");
    const size = Math.min(canvas.width, canvas.height);
    const cx = canvas.width / 2;
    const cy = canvas.height / 2;
    ctx.clearRect(0, 0, canvas.width, canvas.height);
    const fill = config.rgb[cue.color];
    if (cue.color === config.no_color || fill === undefined || !(cue.diameter > 0)) {
      ctx.setLineDash([8, 8]);
      ctx.strokeStyle = "rgb(128, 128, 128)";
      ctx.lineWidth = 2;
      ctx.beginPath();
      ctx.arc(cx, cy, size / 2 - 2, 0, 2 * Math.PI);
      ctx.stroke();
      ctx.setLineDash([]);
      return;
    }
    ctx.fillStyle = fill;
    ctx.beginPath();
    ctx.arc(cx, cy, (cue.diameter * size) / 2, 0, 2 * Math.PI);
    ctx.fill();
  },
};

if (typeof module !== "undefined") {
  module.exports = RlrwsCue;
}

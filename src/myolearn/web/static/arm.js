/* The arm in 3D on a 2D canvas: the true pose and the target pose as a translucent ghost.
 *
 * The chain is the arm's own description (parts.arm.kinematics, see myolearn/arms/kinematics.py): a list
 * of entries, base first, each {name, type: "fixed" | "revolute" | "gripper", joint, translation [m],
 * axis, gripper}. Each entry's point is the previous point plus R * translation; a revolute entry then
 * turns the frame, R = R * Rot(axis, q[joint]); a gripper's two fingers run from its point to
 * point + R (length direction +- w/2 spread), w = width[0] + f (width[1] - width[0]),
 * f = clip((q - closed) / (open - closed), 0, 1). The same arithmetic as chain_points in Python.
 * It is read tolerantly: {joints|chain: [...], tip} as well as a list; offset|translation|origin|xyz
 * and axis|rotation_axis; an entry without a type is a gripper if named hand/grip, else revolute if it
 * has an axis, else fixed; a gripper without its drawing gets one from the joint's limits.
 */
(function () {
  "use strict";

  const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
  const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
  const scale = (a, s) => [a[0] * s, a[1] * s, a[2] * s];
  const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  const norm = (a) => Math.sqrt(dot(a, a));
  const unit = (a) => { const n = norm(a); return n > 0 ? scale(a, 1 / n) : [0, 0, 1]; };
  const I = [1, 0, 0, 0, 1, 0, 0, 0, 1];

  function rot(axis, a) { // Rodrigues: rotation by a (rad) about the unit axis, row-major 3x3
    const [x, y, z] = axis, c = Math.cos(a), s = Math.sin(a), t = 1 - c;
    return [t * x * x + c, t * x * y - s * z, t * x * z + s * y,
            t * x * y + s * z, t * y * y + c, t * y * z - s * x,
            t * x * z - s * y, t * y * z + s * x, t * z * z + c];
  }
  function mul(A, B) {
    const C = new Array(9);
    for (let i = 0; i < 3; i++) for (let j = 0; j < 3; j++) {
      C[3 * i + j] = A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j] + A[3 * i + 2] * B[6 + j];
    }
    return C;
  }
  const apply = (R, v) => [R[0] * v[0] + R[1] * v[1] + R[2] * v[2], R[3] * v[0] + R[4] * v[1] + R[5] * v[2],
                           R[6] * v[0] + R[7] * v[1] + R[8] * v[2]];

  function vec3(v) {
    if (typeof v === "number" && Number.isFinite(v)) return [0, 0, v];
    if (Array.isArray(v) && v.length === 3 && v.every((x) => Number.isFinite(Number(x)))) return v.map(Number);
    if (v && typeof v === "object" && ("x" in v || "y" in v || "z" in v)) {
      return [Number(v.x) || 0, Number(v.y) || 0, Number(v.z) || 0];
    }
    return null;
  }
  const first = (e, keys) => { for (const k of keys) if (e[k] !== undefined && e[k] !== null) return e[k]; };
  const OFFSET = ["offset", "translation", "origin", "xyz", "link", "position", "parent_offset"];
  const AXIS = ["axis", "rotation_axis", "rot_axis"];

  /* The chain from a kinematics description; null if there is none. `limits`: joint -> [lo, hi]. */
  function parseChain(kin, limits) {
    let list = kin, tip = null;
    if (kin && !Array.isArray(kin) && typeof kin === "object") {
      list = kin.joints || kin.chain || kin.links || [];
      tip = vec3(first(kin, ["tip", "tip_offset", "end_effector"]));
    }
    if (!Array.isArray(list) || !list.length) return null;
    const chain = [];
    for (const e of list) {
      if (!e || typeof e !== "object") continue;
      const name = String(first(e, ["name", "joint"]) ?? "");
      const joint = e.joint === undefined ? name : e.joint;
      const axis = vec3(first(e, AXIS));
      let type = String(first(e, ["type", "kind"]) ?? "").toLowerCase();
      if (!type) type = /hand|grip/.test(name) ? "gripper" : axis && norm(axis) > 0 ? "revolute" : "fixed";
      if (type === "tip" || type === "end") type = "fixed";
      chain.push({ name, joint, type, offset: vec3(first(e, OFFSET)) || [0, 0, 0], axis: unit(axis || [0, 0, 1]),
                   gripper: e.gripper && typeof e.gripper === "object" ? e.gripper : null });
    }
    if (tip) chain.push({ name: "tip", joint: null, type: "fixed", offset: tip, axis: [0, 0, 1], gripper: null });
    if (!chain.length) return null;
    const model = { chain, schematic: false };
    finish(model, limits);
    return model;
  }

  function finish(model, limits) {  // the reach, and a drawing for grippers that have none
    let r = 0;
    for (const e of model.chain) r += norm(e.offset);
    model.reach = Math.max(0.05, r);
    for (const e of model.chain) {
      if (e.type !== "gripper" || e.gripper) continue;
      const [lo, hi] = limits[e.joint] || [0, 1];
      e.gripper = { closed: lo, open: hi, length: model.reach * 0.12, direction: [0, 0, 1], spread: [1, 0, 0],
                    width: [0, model.reach * 0.12] };
    }
  }

  /* A schematic chain where the arm has no description: 0.1 m links, axes alternating z and y. */
  function schematic(joints, limits) {
    const chain = joints.map((name, i) => ({ name, joint: name, type: /hand|grip/.test(name) ? "gripper" : "revolute",
                                            offset: [0, 0, i ? 0.1 : 0], axis: i % 2 ? [0, 1, 0] : [0, 0, 1],
                                            gripper: null }));
    const model = { chain, schematic: true };
    finish(model, limits);
    return model;
  }

  /* Every entry's point (m) for joint values q (joint -> value), and the gripper's two finger tips. */
  function forward(model, q) {
    let R = I, p = [0, 0, 0];
    const points = [], fingers = [];
    for (const e of model.chain) {
      p = add(p, apply(R, e.offset));
      points.push(p);
      const v = e.joint == null ? NaN : Number(q[e.joint]);
      if (e.type === "revolute" && Number.isFinite(v)) R = mul(R, rot(e.axis, v));
      else if (e.type === "gripper") {
        const g = e.gripper, span = Number(g.open) - Number(g.closed);
        const f = Number.isFinite(v) && span ? Math.max(0, Math.min(1, (v - g.closed) / span)) : 0.5;
        const w = g.width[0] + f * (g.width[1] - g.width[0]);
        const d = scale(vec3(g.direction) || [0, 0, 1], g.length), s = vec3(g.spread) || [1, 0, 0];
        fingers.push([p, add(p, apply(R, add(d, scale(s, w / 2)))), add(p, apply(R, sub(d, scale(s, w / 2))))]);
      }
    }
    return { points, fingers, R };
  }

  class ArmView {
    constructor(canvas) {
      this.canvas = canvas;
      this.ctx = canvas.getContext("2d");
      this.model = null;
      this.az = -1.25; this.el = 0.3;  // from the side the elbow and wrist flex to (-y), a little ahead
      this.last = null; this.ghost = null;
      this.dirty = true;
      let drag = null;
      canvas.addEventListener("pointerdown", (e) => { drag = [e.clientX, e.clientY]; canvas.setPointerCapture(e.pointerId); });
      canvas.addEventListener("pointermove", (e) => {
        if (!drag) return;
        this.az -= (e.clientX - drag[0]) * 0.01;
        this.el = Math.max(-0.3, Math.min(1.45, this.el + (e.clientY - drag[1]) * 0.01));
        drag = [e.clientX, e.clientY];
        this.dirty = true;
      });
      const end = () => { drag = null; };
      canvas.addEventListener("pointerup", end);
      canvas.addEventListener("pointercancel", end);
    }

    setArm(kinematics, joints, limits) {
      this.model = parseChain(kinematics, limits) || schematic(joints, limits);
      this.reach = this.model.reach;
      this.dirty = true;
    }

    /* Draw the true pose q and the ghost pose g (name -> rad). */
    draw(q, g) {
      if (!this.model) return;
      const c = this.canvas, dpr = window.devicePixelRatio || 1;
      const w = Math.max(50, Math.round(c.clientWidth * dpr)), h = Math.max(50, Math.round(c.clientHeight * dpr));
      if (c.width !== w || c.height !== h) { c.width = w; c.height = h; }
      const ctx = this.ctx;
      ctx.setTransform(1, 0, 0, 1, 0, 0);
      ctx.clearRect(0, 0, w, h);
      const rch = this.reach, target = [0, 0, rch * 0.45], dist = rch * 4;
      const ce = Math.cos(this.el);
      const eye = add(target, scale([ce * Math.cos(this.az), ce * Math.sin(this.az), Math.sin(this.el)], dist));
      const f = unit(sub(target, eye)), r = unit(cross(f, [0, 0, 1])), u = cross(r, f);
      const focal = 0.8 * Math.min(w, h) * dist / rch;
      const proj = (P) => {
        const d = sub(P, eye), z = Math.max(1e-6, dot(d, f)), s = focal / z;
        return [w / 2 + dot(d, r) * s, h * 0.5 - dot(d, u) * s, z, s];
      };
      this._grid(ctx, proj, rch, dpr);
      this.last = forward(this.model, q);
      this.ghost = forward(this.model, g);
      this._arm(ctx, proj, this.last, "#2b5d9b", 1.0, dpr, rch);
      this._arm(ctx, proj, this.ghost, "#e8892c", 0.45, dpr, rch);
      if (this.model.schematic) {
        ctx.globalAlpha = 1; ctx.fillStyle = "#6b7685"; ctx.font = `${12 * dpr}px system-ui`;
        ctx.fillText("schematic: the arm gives no kinematics", 8 * dpr, h - 8 * dpr);
      }
      this.dirty = false;
    }

    _grid(ctx, proj, rch, dpr) {
      const n = 6, step = rch / 3;
      ctx.globalAlpha = 1; ctx.strokeStyle = "#dfe4ea"; ctx.lineWidth = dpr;
      for (let i = -n; i <= n; i++) {
        for (const [a, b] of [[[i * step / 2, -n * step / 2, 0], [i * step / 2, n * step / 2, 0]],
                              [[-n * step / 2, i * step / 2, 0], [n * step / 2, i * step / 2, 0]]]) {
          const pa = proj(a), pb = proj(b);
          ctx.beginPath(); ctx.moveTo(pa[0], pa[1]); ctx.lineTo(pb[0], pb[1]); ctx.stroke();
        }
      }
      const o = proj([0, 0, 0]);
      for (const [axis, color] of [[[1, 0, 0], "#d35454"], [[0, 1, 0], "#4caf50"], [[0, 0, 1], "#4a7bd1"]]) {
        const p = proj(scale(axis, rch * 0.15));
        ctx.strokeStyle = color; ctx.lineWidth = 2 * dpr;
        ctx.beginPath(); ctx.moveTo(o[0], o[1]); ctx.lineTo(p[0], p[1]); ctx.stroke();
      }
      ctx.fillStyle = "#9aa5b1";  // the base
      ctx.beginPath(); ctx.ellipse(o[0], o[1], 0.12 * rch * o[3], 0.05 * rch * o[3], 0, 0, 2 * Math.PI); ctx.fill();
    }

    _arm(ctx, proj, fk, color, alpha, dpr, rch) {
      const segs = [];
      const all = [[0, 0, 0], ...fk.points];
      const pts = all.map(proj);
      for (let i = 1; i < pts.length; i++) {
        if (norm(sub(all[i], all[i - 1])) < 1e-9) continue;
        segs.push([pts[i - 1], pts[i], (pts[i - 1][2] + pts[i][2]) / 2, false]);
      }
      for (const [base, a, b] of fk.fingers) {
        const pb = proj(base);
        for (const tip of [a, b]) { const pt = proj(tip); segs.push([pb, pt, (pb[2] + pt[2]) / 2, true]); }
      }
      segs.sort((a, b) => b[2] - a[2]);
      ctx.globalAlpha = alpha; ctx.strokeStyle = color; ctx.fillStyle = color; ctx.lineCap = "round";
      for (const [a, b, , finger] of segs) {
        ctx.lineWidth = Math.max(2 * dpr, rch * (finger ? 0.03 : 0.07) * (a[3] + b[3]) / 2);
        ctx.beginPath(); ctx.moveTo(a[0], a[1]); ctx.lineTo(b[0], b[1]); ctx.stroke();
      }
      for (const p of pts.slice(1, -1)) {
        ctx.beginPath(); ctx.arc(p[0], p[1], Math.max(3 * dpr, rch * 0.05 * p[3]), 0, 2 * Math.PI); ctx.fill();
      }
      ctx.globalAlpha = 1;
    }
  }

  window.MyoArm = { ArmView, parseChain, forward, schematic, rot };
})();

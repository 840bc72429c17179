// Virtual Tools rollouts on chipmunk-js 6.1.2 (npm `chipmunk@6.1.2`, MIT, installed by `make install`
// from package-lock.json into node_modules/; NODE_PATH names that folder where this file is installed
// outside the checkout), the engine the original
// game runs (tool-games environment/pyGameWorld/node_modules/PhysicsGaming/main.js, Allen et al.
// 2020). This file is vaora-service's own re-statement of how main.js builds a level (object by
// object, in file order, with the same calls in the same order), steps it (PGWorld.step: 10 + 1
// sub-steps of 0.01 s per 0.1 s) and judges it (PGCond_SpecificInGoal / ManyInGoal /
// SpecificTouch), plus the observations sim/vtools needs (first touches of the placed tool, the
// goal object's first change of motion, poses for pictures).
//
// Protocol: one JSON request per stdin line, one JSON reply per stdout line.
//   {"level": {...the level's world dict...}, "polys": [[[x, y], ...], ...] | null,
//    "max_steps": 200, "frame_every": 0, "walls": ["_LeftWall", ...]}
'use strict';
var cp = require('chipmunk');
var readline = require('readline');

var COLTYPE_SOLID = 100, COLTYPE_SENSOR = 101, COLTYPE_BLOCKED = 103;  // main.js:18-22
var STEP = 0.1;  // toolpicker_js.py ToolPicker(basicTimestep=0.1); sub-steps are the level bts
var CHAIN_JERK = 5.0, CHAIN_SPIN_JERK = 0.5;  // as sim/vtools/world.py

function flat(vertices) { var f = []; vertices.forEach(function(v) { f.push(+v[0], +v[1]); }); return f; }
function num(x, d) { return (typeof x === 'undefined' || x === null) ? d : +x; }

// main.js:287 polyValidate and :315 segs2Poly, restated.
function polyValidate(verts) {
  var len = verts.length;
  for (var i = 0; i < len; i += 2) {
    var ax = verts[i], ay = verts[i + 1], bx = verts[(i + 2) % len], by = verts[(i + 3) % len];
    var cx = verts[(i + 4) % len], cy = verts[(i + 5) % len];
    if ((bx - ax) * (cy - by) - (by - ay) * (cx - bx) > 0) return false;
  }
  return true;
}
function rev2d(arr) { var out = []; for (var i = arr.length - 2; i >= 0; i -= 2) out.push(arr[i], arr[i + 1]); return out; }
function isleft(s, e, t) { return (e[0] - s[0]) * (t[1] - s[1]) - (e[1] - s[1]) * (t[0] - s[0]) > 0; }
function endPair(p, ang, r, starting) {
  if (ang <= -Math.PI / 4 && ang >= -Math.PI * 3 / 4) return [[p.x - r, p.y], [p.x + r, p.y]];
  if (ang >= Math.PI / 4 && ang <= Math.PI * 3 / 4) return [[p.x + r, p.y], [p.x - r, p.y]];
  if (ang >= -Math.PI / 4 && ang <= Math.PI / 4) return [[p.x, p.y - r], [p.x, p.y + r]];
  return [[p.x, p.y + r], [p.x, p.y - r]];
}
function segs2Poly(seglist, r) {
  var v = [];
  for (var i = 0; i < seglist.length - 1; i += 2) v.push(new cp.v(seglist[i], seglist[i + 1]));
  var first = endPair(v[0], cp.v.toangle(cp.v.sub(v[1], v[0])), r);
  var prev1 = first[0], prev2 = first[1], polys = [];
  for (i = 1; i < v.length - 1; i++) {
    var pi = v[i], sm = cp.v.sub(v[i - 1], pi), sp = cp.v.sub(v[i + 1], pi);
    var angm = cp.v.toangle(sm), angp = cp.v.toangle(sp);
    var angi = (angm - angp) % (2 * Math.PI);
    var angn = (angp + (angi / 2)) % (2 * Math.PI);
    if (angn < 0) angn += 2 * Math.PI;
    var unitn = cp.v.forangle(angn);
    var xd = unitn.x >= 0 ? r : -r, yd = unitn.y >= 0 ? r : -r;
    var n3 = [pi.x + xd, pi.y + yd], n4 = [pi.x - xd, pi.y - yd];
    if (isleft(prev2, n3, n4)) { var t = n4; n4 = n3; n3 = t; }
    polys.push([prev1[0], prev1[1], prev2[0], prev2[1], n3[0], n3[1], n4[0], n4[1]]);
    prev1 = n4; prev2 = n3;
  }
  var last = endPair(v[v.length - 1], cp.v.toangle(cp.v.sub(v[v.length - 2], v[v.length - 1])), r);
  polys.push([prev1[0], prev1[1], prev2[0], prev2[1], last[0][0], last[0][1], last[1][0], last[1][1]]);
  return polys;
}

function solid(shape, name, e, u) {
  shape.setElasticity(e); shape.setFriction(u); shape.setCollisionType(COLTYPE_SOLID); shape.name = name;
  return shape;
}

// main.js PGPoly, PGBall, PGContainer, PGCompound, PGGoal, PGBlocker: the same calls, same order.
function addObject(space, name, o, d) {
  var density = num(o.density, d.density), e = num(o.elasticity, d.elasticity), u = num(o.friction, d.friction);
  var obj = {name: name, type: o.type, body: null, sensor: null};
  if (o.type === 'Poly') {
    var fv = flat(o.vertices), loc = cp.centroidForPoly(fv);
    cp.recenterPoly(fv);
    var mass = density * cp.areaForPoly(fv), imom = cp.momentForPoly(mass, fv, cp.vzero);
    if (mass === 0) {
      space.addShape(solid(new cp.PolyShape(space.staticBody, fv, loc), name, e, u));
    } else {
      obj.body = new cp.Body(mass, imom);
      var sh = solid(new cp.PolyShape(obj.body, fv, cp.vzero), name, e, u);
      obj.body.setPos(new cp.v(loc.x, loc.y));
      space.addBody(obj.body); space.addShape(sh);
    }
  } else if (o.type === 'Ball') {
    var r = +o.radius, m = density * (Math.PI * r * r), im = cp.momentForCircle(m, 0, r, cp.vzero);
    var p = new cp.v(+o.position[0], +o.position[1]);
    if (m === 0) {
      space.addShape(solid(new cp.CircleShape(space.staticBody, r, p), name, e, u));
    } else {
      obj.body = new cp.Body(m, im);
      var cs = solid(new cp.CircleShape(obj.body, r, cp.vzero), name, e, u);
      obj.body.setPos(p); space.addBody(obj.body); space.addShape(cs);
    }
  } else if (o.type === 'Container') {
    var rr = +o.width / 2, f = flat(o.points), cl = cp.centroidForPoly(f);
    if (density !== 0) cp.recenterPoly(f);
    var segs = [];
    for (var i = 0; i < f.length - 1; i += 2) segs.push(new cp.v(f[i], f[i + 1]));
    var area = Math.PI * rr * rr, mom = 0;
    for (i = 0; i < segs.length - 1; i++) {
      var la = 2 * rr * cp.v.dist(segs[i], segs[i + 1]);
      area += la; mom += cp.momentForSegment(la * density, segs[i], segs[i + 1]);
    }
    var cm = density * area, ub;
    if (cm === 0) { ub = space.staticBody; } else { obj.body = ub = new cp.Body(cm, mom); space.addBody(obj.body); }
    segs2Poly(f, rr).forEach(function(pl) { space.addShape(solid(new cp.PolyShape(ub, pl, cp.vzero), name, e, u)); });
    if (!polyValidate(f)) f = rev2d(f);
    obj.sensor = new cp.PolyShape(ub, f, cp.vzero);
    obj.sensor.sensor = true; obj.sensor.setCollisionType(COLTYPE_SENSOR); obj.sensor.name = name;
    space.addShape(obj.sensor);
    if (cm !== 0) obj.body.setPos(cl);
  } else if (o.type === 'Compound') {
    if (density === 0) {
      o.polys.forEach(function(pl) { space.addShape(solid(new cp.PolyShape(space.staticBody, flat(pl), cp.vzero), name, e, u)); });
    } else {
      var cents = [], fl = [], areas = [], tot = 0, gx = 0, gy = 0;
      o.polys.forEach(function(pl) { var fp = flat(pl); cents.push(cp.centroidForPoly(fp)); cp.recenterPoly(fp); fl.push(fp); areas.push(cp.areaForPoly(fp)); });
      for (i = 0; i < cents.length; i++) { gx += cents[i].x * areas[i]; gy += cents[i].y * areas[i]; tot += areas[i]; }
      gx /= tot; gy /= tot;
      var shapes = [], cmom = 0;
      for (i = 0; i < fl.length; i++) {
        var off = new cp.v(cents[i].x - gx, cents[i].y - gy);
        cmom += cp.momentForPoly(density * areas[i], fl[i], off);
        shapes.push(new cp.PolyShape(null, fl[i], off));
      }
      obj.body = new cp.Body(tot * density, cmom);
      shapes.forEach(function(s) { s.setBody(obj.body); space.addShape(solid(s, name, e, u)); });
      obj.body.setPos(new cp.v(gx, gy));
      space.addBody(obj.body);
    }
  } else if (o.type === 'Goal') {
    obj.sensor = new cp.PolyShape(space.staticBody, flat(o.vertices), cp.vzero);
    obj.sensor.sensor = true; obj.sensor.setCollisionType(COLTYPE_SENSOR); obj.sensor.name = name;
    space.addShape(obj.sensor);
  } else {
    throw new Error('unsupported object type ' + o.type);
  }
  if (obj.body !== null) { var vel = o.velocity || [0, 0]; obj.body.setVel(new cp.v(+vel[0], +vel[1])); }  // addX: setVel
  return obj;
}

function rollout(req) {
  var d = JSON.parse(JSON.stringify(req.level));
  if (req.polys) d.objects.PLACED = {type: 'Compound', color: 'blue', density: 1, polys: req.polys};  // addTool
  // Shape ids key contacts (cp.js hashPair(shape.hashid, vertex)), so each rollout starts them
  // from 0, as a fresh node per placement does: same request, same outcome, whatever ran before.
  cp.resetShapeIdCounter();
  var space = new cp.Space();
  space.gravity = new cp.v(0, -d.gravity);
  var objects = {}, time = 0, walls = {};
  (req.walls || []).forEach(function(w) { walls[w] = true; });
  var g = d.gcond, kind = g.type, dur = g.duration, tin = 0, inside = [];
  var goalObjs = g.objlist || [g.obj];
  var track = {step: 0, first: [], firstStep: null, pending: null, hit: null};

  function sensorBegin(arb) {
    var s = arb.getShapes(), o = objects[s[0].name], gl = objects[s[1].name];
    if (gl.name !== g.goal) return false;
    if (kind === 'SpecificInGoal' && o.name === g.obj) tin = time;
    if (kind === 'ManyInGoal' && goalObjs.indexOf(o.name) !== -1 && inside.indexOf(o.name) === -1) {
      inside.push(o.name); if (inside.length === 1) tin = time;
    }
    return false;  // main.js sgbeg
  }
  function sensorEnd(arb) {
    var s = arb.getShapes(), o = objects[s[0].name], gl = objects[s[1].name];
    if (kind === 'SpecificInGoal' && gl.name === g.goal && o.name === g.obj) {
      var bp = o.body.p;
      if (!gl.sensor.pointQuery(new cp.v(bp.x, bp.y))) tin = 0;
    }
    if (kind === 'ManyInGoal') {
      var k = inside.indexOf(o.name);
      if (gl.name === g.goal && k !== -1) { inside.splice(k, 1); if (inside.length === 0) tin = 0; }
    }
    return false;
  }
  function solidBegin(arb) {
    var s = arb.getShapes(), n1 = s[0].name, n2 = s[1].name;
    if (kind === 'SpecificTouch' && ((n1 === g.goal && n2 === g.obj) || (n1 === g.obj && n2 === g.goal))) tin = time;
    if (n1 === 'PLACED' || n2 === 'PLACED') {
      var other = n1 === 'PLACED' ? s[1] : s[0], tool = objects.PLACED.body;
      if (track.firstStep === null || track.firstStep === track.step) {
        track.firstStep = track.step; if (track.first.indexOf(other.name) === -1) track.first.push(other.name);
      }
      if (track.hit === null && track.pending === null && !walls[other.name]) {
        var target = other.body.isStatic() ? tool : other.body, c = arb.contacts[0];
        track.pending = {name: other.name, point: [c.p.x, c.p.y], target: target,
                         v0: [target.vx, target.vy], w0: target.w, incoming: [tool.vx, tool.vy]};
      }
    }
    return true;
  }
  function solidEnd(arb) {
    var s = arb.getShapes(), n1 = s[0].name, n2 = s[1].name;
    if (kind === 'SpecificTouch' && ((n1 === g.goal && n2 === g.obj) || (n1 === g.obj && n2 === g.goal))) tin = 0;
  }
  // main.js:1417-1452: the four handlers (PLACED-* never fires: addTool adds a SOLID Compound).
  space.addCollisionHandler(COLTYPE_SOLID, COLTYPE_SOLID, solidBegin, null, null, solidEnd);
  space.addCollisionHandler(COLTYPE_SOLID, COLTYPE_SENSOR, sensorBegin, null, null, sensorEnd);

  for (var nm in d.objects) objects[nm] = addObject(space, nm, d.objects[nm], d.defaults);
  for (nm in d.blocks) {
    var b = new cp.PolyShape(space.staticBody, flat(d.blocks[nm].vertices), cp.vzero);
    b.sensor = true; b.setCollisionType(COLTYPE_BLOCKED); b.name = nm; space.addShape(b);
  }
  function won() { return tin !== 0 && Math.max(dur - (time - tin), 0) === 0; }  // remainingTime() === 0

  var goal = objects[goalObjs[0]].body, chain = null;
  var lastV = [0, 0], lastW = 0, lastDv = [0, 0], lastDw = 0, frames = [], solved = false, n = 0;
  function poses() {
    var out = {};
    for (var k in objects) if (objects[k].body) out[k] = [objects[k].body.p.x, objects[k].body.p.y, objects[k].body.a];
    return out;
  }
  if (req.frame_every > 0) frames.push([0, poses()]);
  var bts = +d.bts, nsub = Math.floor(STEP / bts), rem = bts % STEP;  // main.js:1459: 10, then 0.01 % 0.1
  while (n < req.max_steps) {
    n++; track.step = n; time += STEP;
    for (var i = 0; i <= nsub; i++) {
      space.step(i < nsub ? bts : rem);
      if (track.pending !== null) {
        var pd = track.pending, t = pd.target;
        track.hit = {step: n, name: pd.name, point: pd.point, dv: [t.vx - pd.v0[0], t.vy - pd.v0[1]],
                     dw: t.w - pd.w0, incoming: pd.incoming};
        track.pending = null;
      }
    }
    if (chain === null && goal) {
      var v = [goal.vx, goal.vy], w = goal.w, dv = [v[0] - lastV[0], v[1] - lastV[1]], dw = w - lastW;
      if (track.firstStep !== null && (Math.hypot(dv[0] - lastDv[0], dv[1] - lastDv[1]) > CHAIN_JERK || Math.abs(dw - lastDw) > CHAIN_SPIN_JERK)) {
        chain = {step: n, position: [goal.p.x, goal.p.y], velocity: v, spin: w};
      }
      lastV = v; lastW = w; lastDv = dv; lastDw = dw;
    }
    solved = won();
    if (req.frame_every > 0 && (n % req.frame_every === 0 || solved || n === req.max_steps)) frames.push([n, poses()]);
    if (solved) break;
  }
  return {solved: solved, steps: n, first: track.first, first_step: track.firstStep, hit: track.hit,
          chain: chain, frames: frames};
}

var rl = readline.createInterface({input: process.stdin, terminal: false});
rl.on('line', function(line) {
  var out;
  try { out = rollout(JSON.parse(line)); } catch (err) { out = {error: String(err && err.stack || err)}; }
  process.stdout.write(JSON.stringify(out) + '\n');
});

// Substep stage 3 of 3: the strain limit, soft pins, then cloth and body
// contact, from `work` into `pos` (reading `work` and writing `pos` keeps
// the neighbours' positions unchanged while they are read).
// Strain limit (Provot 1995): each stretch edge longer than
// (1 + max_stretch) × its rest length is shortened to it, both ends moving
// by their share of the inverse mass; a vertex takes the mean of its
// over-long edges' corrections (a Jacobi pass against its neighbours'
// positions before it: this is the last of Config::strain_limit_passes,
// the others are limit.wgsl's). Positions set the next velocities, so
// the limit removes the motion that stretched the edge, as Provot's does.
// Body collision: the body moves within the frame, its vertices interpolated
// between the frame's start and end. Each cloth vertex checks the candidate
// triangles found for it on the CPU once per frame (unused slots last) and
// takes the nearest, then walks over the body's triangles from it to the
// locally nearest point (`walk`). Inside or outside is decided at that closest point by
// its feature's angle-weighted pseudo-normal (face, edge or vertex;
// Bærentzen and Aanæs 2005), which is exact for a closed mesh where the face
// normal alone misjudges points beside an edge or a corner. A vertex closer
// than the margin in front is pushed out to the margin; one behind the
// surface is put back in front of it if it was outside at the substep's
// start (it crossed during this substep), by no more than it travelled
// relative to the body plus a margin, so that a vertex whose nearest
// candidate is the far side of a limb cannot be thrown through it; one
// already inside then is eased out by a margin more. Friction removes part of its motion relative to
// the body.
// CPU twin: crates/c3d-sim/src/cpu/solver.rs `collide`.

#import step_params

@group(0) @binding(0) var<uniform> p: StepParams;
@group(0) @binding(1) var<storage, read> work: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> pos: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> prev: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> body_from: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read> body_to: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read> tris: array<vec4<u32>>;
// Up to 4 candidate triangles per cloth vertex; 0xffffffff = none.
@group(0) @binding(7) var<storage, read> candidates: array<vec4<u32>>;
// The body's vertices at this substep (predict.wgsl).
@group(0) @binding(8) var<storage, read> body_now: array<vec4<f32>>;
// The cloth's triangles, and per vertex up to 4 triangles of the garment
// just inside its own (found on the CPU once per frame); 0xffffffff = none.
@group(0) @binding(9) var<storage, read> faces: array<vec4<u32>>;
@group(0) @binding(10) var<storage, read> layer_candidates: array<vec4<u32>>;
// Soft pins: goal xyz = rest position, w = pin weight (0 = none); a soft pin
// attached to the body (attach w >= 0, see predict.wgsl) aims at the body instead.
@group(0) @binding(11) var<storage, read> goal: array<vec4<f32>>;
@group(0) @binding(12) var<storage, read> attach: array<vec4<f32>>;
// Per vertex up to 4 triangles of its own garment beyond its two-ring
// (self-contact); bit 31 set = the vertex was behind the triangle at the
// frame's start, and stays there.
@group(0) @binding(13) var<storage, read> self_candidates: array<vec4<u32>>;
// The body's angle-weighted pseudo-normals at the frame's start and end:
// per body vertex (start, end), and per body triangle its three edges'
// (start e0 e1 e2, end e0 e1 e2), edge k from corner k to corner k + 1.
@group(0) @binding(14) var<storage, read> vertex_normals: array<vec4<f32>>;
@group(0) @binding(15) var<storage, read> edge_normals: array<vec4<f32>>;
// The stretch edges by vertex (CSR): vertex i's are
// stretch_edges[stretch_offsets[i] .. stretch_offsets[i + 1]], each (the
// other end, bits of the rest length).
@group(0) @binding(16) var<storage, read> stretch_offsets: array<u32>;
@group(0) @binding(17) var<storage, read> stretch_edges: array<vec2<u32>>;
// Per body triangle, the triangle across each edge k (corner k to k + 1);
// 0xffffffff on a boundary.
@group(0) @binding(18) var<storage, read> body_adjacent: array<vec4<u32>>;

// Closest-point features (crates/c3d-core/src/geometry.rs): corner k,
// edge k (corner k to k + 1), or the face.
const VERTEX: u32 = 0u;
const EDGE: u32 = 3u;
const FACE: u32 = 6u;

fn body_at(v: u32) -> vec3<f32> {
    return body_now[v].xyz;
}

#import attach

struct Closest {
    point: vec3<f32>,
    feature: u32,
}

// Closest point on triangle abc to q and the feature it lies on (Ericson
// 5.1.5).
fn closest_feature(q: vec3<f32>, a: vec3<f32>, b: vec3<f32>, c: vec3<f32>) -> Closest {
    let ab = b - a;
    let ac = c - a;
    let ap = q - a;
    let d1 = dot(ab, ap);
    let d2 = dot(ac, ap);
    if d1 <= 0.0 && d2 <= 0.0 { return Closest(a, VERTEX); }
    let bp = q - b;
    let d3 = dot(ab, bp);
    let d4 = dot(ac, bp);
    if d3 >= 0.0 && d4 <= d3 { return Closest(b, VERTEX + 1u); }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 { return Closest(a + ab * (d1 / (d1 - d3)), EDGE); }
    let cp = q - c;
    let d5 = dot(ab, cp);
    let d6 = dot(ac, cp);
    if d6 >= 0.0 && d5 <= d6 { return Closest(c, VERTEX + 2u); }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 { return Closest(a + ac * (d2 / (d2 - d6)), EDGE + 2u); }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return Closest(b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6))), EDGE + 1u);
    }
    let denom = 1.0 / (va + vb + vc);
    return Closest(a + ab * (vb * denom) + ac * (vc * denom), FACE);
}

fn closest(q: vec3<f32>, a: vec3<f32>, b: vec3<f32>, c: vec3<f32>) -> vec3<f32> {
    return closest_feature(q, a, b, c).point;
}

// The closest point to x on body triangle t at this substep.
fn closest_on_body(x: vec3<f32>, t: u32) -> Closest {
    let f = tris[t];
    return closest_feature(x, body_at(f.x), body_at(f.y), body_at(f.z));
}

// The pseudo-normal of body triangle t (corners a, b, c at frame fraction
// s) at feature `feature`: the face's own normal, or its edge's or
// corner's, interpolated between the frame's start and end.
fn pseudo_normal(t: u32, f: vec4<u32>, a: vec3<f32>, b: vec3<f32>, c: vec3<f32>, feature: u32, s: f32) -> vec3<f32> {
    if feature == FACE {
        return normalize(cross(b - a, c - a));
    }
    if feature >= EDGE {
        let k = feature - EDGE;
        return normalize(mix(edge_normals[6u * t + k].xyz, edge_normals[6u * t + 3u + k].xyz, s));
    }
    let v = f[feature];
    return normalize(mix(vertex_normals[2u * v].xyz, vertex_normals[2u * v + 1u].xyz, s));
}

// Was cloth vertex i inside the body at the substep's start: behind the
// nearest of its candidates then (body and vertex at that instant)?
fn inside_at_start(i: u32) -> bool {
    let s0 = max(p.alpha - 1.0 / f32(max(p.substeps, 1u)), 0.0);
    let x0 = prev[i].xyz;
    let cand = candidates[i];
    var best = 1e30;
    var side = 1.0;
    for (var k = 0u; k < 4u; k++) {
        let t = cand[k];
        if t >= p.body_tris {
            break;
        }
        let f = tris[t];
        let a = mix(body_from[f.x].xyz, body_to[f.x].xyz, s0);
        let b = mix(body_from[f.y].xyz, body_to[f.y].xyz, s0);
        let c = mix(body_from[f.z].xyz, body_to[f.z].xyz, s0);
        let h = closest_feature(x0, a, b, c);
        let dist2 = dot(x0 - h.point, x0 - h.point);
        if dist2 < best {
            best = dist2;
            side = dot(x0 - h.point, pseudo_normal(t, f, a, b, c, h.feature, s0));
        }
    }
    return best < 1e30 && side < 0.0;
}

// How many triangles `walk` may step over.
const WALK_STEPS: u32 = 8u;

// How many triangles of a corner's fan `walk` looks at, each way round.
const FAN_MOST: u32 = 12u;

struct Walked {
    hit: Closest,
    tri: u32,
}

struct Nearest {
    d2: f32,
    tri: u32,
    hit: Closest,
}

// Which corner of f is body vertex v (3: none).
fn corner_of(f: vec4<u32>, v: u32) -> u32 {
    if f.x == v {
        return 0u;
    }
    if f.y == v {
        return 1u;
    }
    if f.z == v {
        return 2u;
    }
    return 3u;
}

// The walk's nearest so far (`tri` and `hit` at squared distance `d2`),
// with triangle u's closest point to x if that is nearer.
fn keep_nearer(n: Nearest, x: vec3<f32>, u: u32) -> Nearest {
    let h = closest_on_body(x, u);
    let d2 = dot(x - h.point, x - h.point);
    if d2 < n.d2 {
        return Nearest(d2, u, h);
    }
    return n;
}

// From body triangle t, whose closest point to x is h, step to the nearest
// triangle across the edge that point lies on, or round the whole fan of
// the corner it is, while that one's closest point is nearer: the body's
// locally nearest point, which the frame's candidates miss when the vertex
// has slid off them within the frame. Its pseudo-normal is the one that
// tells inside from outside; a far candidate's edge or corner misjudges it
// (a dress hem read 3 mm inside a body edge 2.8 cm away and was pulled
// back to it every substep, its edges at 5 × rest). At a corner, the two
// triangles across its edges share it, so they are seldom nearer; the
// rest of its fan can be (a dress's chest read 1 mm inside a corner 5.8 mm
// away, 2.8 mm from a triangle two round the fan, and was pulled 3.6 mm
// in: 117 % strain for a frame).
fn walk(x: vec3<f32>, t0: u32, h0: Closest) -> Walked {
    var n = Nearest(dot(x - h0.point, x - h0.point), t0, h0);
    for (var step = 0u; step < WALK_STEPS; step++) {
        let t = n.tri;
        let h = n.hit;
        if h.feature == FACE {
            break;
        }
        if h.feature >= EDGE {
            let u = body_adjacent[t][h.feature - EDGE];
            if u < p.body_tris {
                n = keep_nearer(n, x, u);
            }
        } else {
            // Round the corner's fan one way from t, and the other way if
            // that one met the body's boundary first.
            let v = tris[t][h.feature];
            for (var way = 0u; way < 2u; way++) {
                var u = t;
                var c = h.feature;
                var closed = false;
                for (var k = 0u; k < FAN_MOST; k++) {
                    var e = c;
                    if way == 1u {
                        e = (c + 2u) % 3u;
                    }
                    let w = body_adjacent[u][e];
                    if w >= p.body_tris || w == t {
                        closed = w == t;
                        break;
                    }
                    let cw = corner_of(tris[w], v);
                    if cw == 3u {
                        break;
                    }
                    n = keep_nearer(n, x, w);
                    u = w;
                    c = cw;
                }
                if closed {
                    break;
                }
            }
        }
        if n.tri == t {
            break;
        }
    }
    return Walked(n.hit, n.tri);
}

// Body contact of cloth vertex i at x: the pushed-out position (or x).
fn body_contact(i: u32, x: vec3<f32>) -> vec3<f32> {
    let cand = candidates[i];
    var best = 1e30;
    var hit = Closest(vec3<f32>(0.0), FACE);
    var tri = 0u;
    for (var k = 0u; k < 4u; k++) {
        let t = cand[k];
        if t >= p.body_tris {
            break;
        }
        let h = closest_on_body(x, t);
        let dist2 = dot(x - h.point, x - h.point);
        if dist2 < best {
            best = dist2;
            hit = h;
            tri = t;
        }
    }
    if best >= 1e30 {
        return x;
    }
    let walked = walk(x, tri, hit);
    hit = walked.hit;
    tri = walked.tri;
    let f = tris[tri];
    let normal = pseudo_normal(tri, f, body_at(f.x), body_at(f.y), body_at(f.z), hit.feature, p.alpha);
    let depth = dot(x - hit.point, normal);
    if depth >= p.margin {
        return x;
    }
    // The body contact's friction and recovery use the triangle's motion
    // over the frame.
    let tri_motion = (body_to[f.x].xyz + body_to[f.y].xyz + body_to[f.z].xyz
        - body_from[f.x].xyz - body_from[f.y].xyz - body_from[f.z].xyz) / 3.0;
    let body_step = tri_motion / f32(max(p.substeps, 1u));
    // In front: out to the margin along the normal. Behind: back to the
    // surface point plus the margin, but never farther than the vertex
    // travelled relative to the body this substep plus a margin: it was
    // outside at the substep's start, so the surface lies within that
    // reach, and a farther surface point is the far side of a limb. A
    // vertex already inside at the substep's start is eased out instead by
    // two margins beyond its travel, so that it gains on any pull inward.
    var y = x + normal * (p.margin - depth);
    if depth < 0.0 {
        y = hit.point + normal * p.margin;
        var most = length(x - prev[i].xyz - body_step) + p.margin;
        if inside_at_start(i) {
            most += p.margin;
        }
        let step = y - x;
        y = x + step * min(1.0, most / max(length(step), 1e-12));
    }
    // Friction: remove up to mu x push of the tangential motion relative to
    // the body, the push counted up to one margin: a vertex found deep
    // inside a limb must not lock onto it (an unbounded budget grows with
    // the depth and carries the vertex along with the limb).
    let rel = (y - prev[i].xyz) - body_step;
    let tangential = rel - normal * dot(rel, normal);
    let tl = length(tangential);
    if tl > 0.0 {
        let cut = min(tl, p.friction * min(p.margin - depth, p.margin));
        y = y - tangential * (cut / tl);
    }
    return y;
}

// The nearest of a vertex's candidate cloth triangles (indices into
// `faces`, bit 31 a side tag, 0xffffffff ends the list), at this substep's
// constrained positions; degenerate triangles are skipped.
struct FaceHit {
    dist2: f32,
    point: vec3<f32>,
    // Unit normal of the triangle's winding.
    normal: vec3<f32>,
    // Bit 31 of the winning candidate.
    tag: u32,
    // How far x lies past the winner's farthest open edge (past_open_edge).
    past: f32,
}

// How far x lies past the farthest open edge of triangle (a, b, c) with unit
// normal n (bit k of `open`: the edge from corner k to corner k + 1), in the
// triangle's plane, outward; negative within all of them or with none.
fn past_open_edge(x: vec3<f32>, a: vec3<f32>, b: vec3<f32>, c: vec3<f32>, n: vec3<f32>, open: u32) -> f32 {
    var past = -1.0;
    var corner = array<vec3<f32>, 4>(a, b, c, a);
    for (var k = 0u; k < 3u; k++) {
        if (open & (1u << k)) != 0u {
            let e = cross(corner[k + 1u] - corner[k], n);
            var m = vec3<f32>(0.0);
            if dot(e, e) > 0.0 {
                m = normalize(e);
            }
            past = max(past, dot(x - corner[k], m));
        }
    }
    return past;
}

// A layering push's weight by how far the vertex lies past the inner
// garment's open edge: all of it up to the edge, none from OPEN_EDGE_RAMP
// beyond (a top hugging the body above a waistband is beside the trousers,
// not under them).
const OPEN_EDGE_RAMP: f32 = 0.001;
fn beside_open_edge(past: f32) -> f32 {
    return clamp(1.0 - past / OPEN_EDGE_RAMP, 0.0, 1.0);
}

fn nearest_face(x: vec3<f32>, cand: vec4<u32>) -> FaceHit {
    var hit = FaceHit(1e30, vec3<f32>(0.0), vec3<f32>(0.0), 0u, -1.0);
    for (var k = 0u; k < 4u; k++) {
        let t = cand[k];
        if t == 0xffffffffu {
            break;
        }
        let f = faces[t & 0x7fffffffu];
        let a = work[f.x].xyz;
        let b = work[f.y].xyz;
        let c = work[f.z].xyz;
        let n = cross(b - a, c - a);
        let q = closest(x, a, b, c);
        let dist2 = dot(x - q, x - q);
        if dist2 < hit.dist2 && dot(n, n) > 0.0 {
            let normal = normalize(n);
            var past = -1.0;
            if f.w != 0u {
                past = past_open_edge(x, a, b, c, normal, f.w);
            }
            hit = FaceHit(dist2, q, normal, t >> 31u, past);
        }
    }
    return hit;
}

// How far from its nearest inner face, in layer gaps, an outer vertex is
// judged by it (1 cm at the default gap). An inner garment is an open
// sheet: farther off, being "behind" its nearest face says nothing. A
// running top's chest vertex read 11 cm behind a skirt's waistband face
// 22 cm below it, whose normal points down, and a walking T-shirt's hem
// 6 cm behind a trousers' crotch face; each was pulled 4 mm a substep
// toward it, and its 1–3 mm edges reached 118 % and 412 % strain.
const LAYER_REACH: f32 = 5.0;

// Garment layering: a vertex of an outer garment is kept `layer_gap` in
// front of the garment just inside it, whose normals point away from the
// body. Only the outer vertex moves: one-sided, so the result is a
// per-vertex gather.
fn layer_contact(i: u32, x: vec3<f32>) -> vec3<f32> {
    let hit = nearest_face(x, layer_candidates[i]);
    if hit.dist2 >= LAYER_REACH * LAYER_REACH * p.layer_gap * p.layer_gap {
        return x;
    }
    let depth = dot(x - hit.point, hit.normal);
    if depth >= p.layer_gap {
        return x;
    }
    var y = x + hit.normal * (p.layer_gap - depth);
    if depth < 0.0 {
        y = hit.point + hit.normal * p.layer_gap;
    }
    // Only a vertex over or under the face, not beside it: past the inner
    // garment's edge (a shirt above a skirt's waistband) the nearest point
    // is on that edge, and pulling the vertex onto it drags the outer
    // garment down the body. The weight ramps from none at 60° between the
    // offset and the normal to all at 45°: a smooth ramp, not a cut, so
    // that roundings can't flip the decision between GPU and CPU.
    // And not past the inner garment's open edge: a top hugging the body
    // just above a waistband lies inward of the waistband's plane, with its
    // offset from the edge along the normal, and was snapped down onto it.
    let cos2 = depth * depth / max(hit.dist2, 1e-20);
    y = x + (y - x) * clamp((cos2 - 0.25) * 4.0, 0.0, 1.0) * beside_open_edge(hit.past);
    // A vertex found through the inner garment (tangled cloth, up to
    // LAYER_REACH gaps) comes back over several substeps: at most two gaps per substep, so the
    // correction cannot turn into a burst of speed.
    let step = y - x;
    let len = length(step);
    let most = 2.0 * p.layer_gap;
    if len > most {
        y = x + step * (most / len);
    }
    return y;
}

// A garment's contact with itself: the vertex keeps half `layer_gap` on the
// side of its nearest candidate triangle that it started the frame on (the
// tag), when it is within three gaps of it. One-sided like layering; the
// correction is bounded to two gaps per substep.
fn self_contact(i: u32, x: vec3<f32>) -> vec3<f32> {
    let hit = nearest_face(x, self_candidates[i]);
    if hit.dist2 >= 9.0 * p.layer_gap * p.layer_gap {
        return x;
    }
    var normal = hit.normal;
    if hit.tag == 1u {
        normal = -normal;
    }
    // Half the layering gap: a garment's own folds lie closer.
    let gap = 0.5 * p.layer_gap;
    let depth = dot(x - hit.point, normal);
    if depth >= gap {
        return x;
    }
    return x + normal * min(gap - depth, 2.0 * p.layer_gap);
}

#import strain_limit

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= p.count {
        return;
    }
    let a = work[i];
    if a.w == 0.0 {
        pos[i] = a;
        return;
    }
    var x = strain_limit(i, a.xyz, a.w);
    // Soft pin: an XPBD spring of weight·PIN_RATE per unit mass to the goal.
    let g = goal[i];
    if g.w > 0.0 {
        var aim = g.xyz;
        let at = attach[i];
        if at.w >= 0.0 {
            aim = attached(at);
        }
        x = x + (aim - x) / (1.0 + 1.0 / (g.w * PIN_RATE * p.dt * p.dt));
    }
    let y = body_contact(i, layer_contact(i, self_contact(i, x)));
    pos[i] = vec4<f32>(y, a.w);
}

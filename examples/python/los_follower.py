"""The LOS leader-follower method in Python: a port of the project's Rust
method (agent::los) for the open field, to start a method of your own from.

Followers fly the LOS guidance law (thesis eqs. 3.3-3.14) to their slot
behind the leader and yield to vehicles that outrank them (eqs.
3.15-3.16), with the same operations in the same order as the Rust laws
(docs/algorithms.md §2-4), so a swarm of Python followers flies the Rust
one's trajectory to the last few bits. Attributes are ranked by distance
to the goal (listing A.2) or fixed by the scenario; a lost vehicle keeps
its slot empty, a lost leader is replaced by the highest attribute.

What the Rust method does beyond that is left out here: the leader's
chokepoint evidence from its LiDAR (the gap, stopping the swarm at a
narrow one, holding for a body on the path), the heir leader's rejoin of
the lost leader's line, the relay of the leader's position to those who
cannot hear it, the braking-aware laws of vehicles with inertia and the
ghosts of lost neighbours. A Python leader flies straight to each goal.
"""

import math

import swarmpass
from swarmpass import AVOIDING, DONE, HOLDING, OBSTACLE_SEEN, Beacon

X = (1.0, 0.0, 0.0)
Y = (0.0, 1.0, 0.0)
Z = (0.0, 0.0, 1.0)
IDENTITY = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


# ---- vectors and matrices as tuples, in nalgebra's order of operations --
def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def scale(k, a):
    return (k * a[0], k * a[1], k * a[2])


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def norm(a):
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def try_normalize(a, eps):
    n = norm(a)
    return None if n <= eps else (a[0] / n, a[1] / n, a[2] / n)


def horizontal(a):
    return (a[0], a[1], 0.0)


def mat_vec(m, v):
    (a, b, c), (d, e, f), (g, h, i) = m
    x, y, z = v
    return (a * x + b * y + c * z, d * x + e * y + f * z, g * x + h * y + i * z)


def mat_mul(m, n):
    (a, b, c), (d, e, f), (g, h, i) = m
    (p, q, r), (s, t, u), (v, w, x) = n
    return (
        (a * p + b * s + c * v, a * q + b * t + c * w, a * r + b * u + c * x),
        (d * p + e * s + f * v, d * q + e * t + f * w, d * r + e * u + f * x),
        (g * p + h * s + i * v, g * q + h * t + i * w, g * r + h * u + i * x),
    )


def rodrigues(u, theta):
    """R(u, θ) = cosθ I + sinθ [u]x + (1 − cosθ) u uᵀ (eq. 3.5), term by
    term in nalgebra's order (the zeros' products kept: their signs)."""
    s, c = math.sin(theta), math.cos(theta)
    x, y, z = u
    t = 1.0 - c
    one, zero = 1.0 * c, 0.0 * c
    return (
        (one + 0.0 * s + (x * x) * t, zero + (-z) * s + (x * y) * t, zero + y * s + (x * z) * t),
        (zero + z * s + (y * x) * t, one + 0.0 * s + (y * y) * t, zero + (-x) * s + (y * z) * t),
        (zero + (-y) * s + (z * x) * t, zero + x * s + (z * y) * t, one + 0.0 * s + (z * z) * t),
    )


def leader_axes(v_hat):
    """The leader's local x and z axes: images of e_x, e_z under R0, which
    turns world y onto v_hat (listing A.5); for v_hat = -e_y, about e_z."""
    axis = cross(Y, v_hat)
    angle = math.atan2(norm(axis), dot(Y, v_hat))
    u = try_normalize(axis, 1e-12)
    if u is not None:
        r0 = rodrigues(u, angle)
    elif angle > math.pi / 2.0:
        r0 = rodrigues(Z, math.pi)
    else:
        r0 = IDENTITY
    return mat_vec(r0, X), mat_vec(r0, Z)


def slot_offset(slot, v_hat):
    """D_vec = D R(x_l, φ) R(z_l, ψ) v̂_l (eq. 3.4)."""
    distance, yaw, pitch = slot
    x_l, z_l = leader_axes(v_hat)
    (a, b, c), (d, e, f), (g, h, i) = rodrigues(x_l, pitch)
    r1 = ((distance * a, distance * b, distance * c), (distance * d, distance * e, distance * f),
          (distance * g, distance * h, distance * i))
    return mat_vec(mat_mul(r1, rodrigues(z_l, yaw)), v_hat)


def follower_velocity(l, v_leader, v_hat, g):
    """ν ν̂ (eqs. 3.10-3.14) for tracking vector l (eq. 3.8-3.9)."""
    h = g["k0"] + g["k_l"] / (1.0 + norm(l) / g["l_u"])  # eq. 3.13
    nu_hat = try_normalize(add(l, scale(h, v_hat)), 1e-12)  # eq. 3.12
    if nu_hat is None:
        return (0.0, 0.0, 0.0)
    along = dot(l, v_hat)
    if g["speed_law"] == "listing-abs":
        along = abs(along)
    nu = norm(v_leader) * (1.0 + (2.0 * g["k_p"] / math.pi) * math.atan(along / g["k_s"]))  # eq. 3.14
    return scale(nu, nu_hat)  # eq. 3.10


def outranks(a, b):
    """The leader first, then higher attributes over lower (thesis 3.4)."""
    if (a == 1) != (b == 1):
        return a == 1
    return a > b


def yield_velocity(me, position, others, radius):
    """Back away from the highest-ranked vehicle that outranks us within
    `radius`, at its horizontal speed (eqs. 3.15-3.16); None: none."""
    best = None
    for attribute, p, v in others:
        if outranks(attribute, me) and norm(horizontal(sub(position, p))) < radius:
            if best is None or not outranks(best[0], attribute):
                best = (attribute, p, v)
    if best is None:
        return None
    away = try_normalize(horizontal(sub(position, best[1])), 1e-12)
    if away is None:
        return None
    return scale(norm(horizontal(best[2])), away)


def assign_by_distance(positions, goal):
    """Listing A.2: the nearest leads (1), the rest N, N-1, ..., 2 by
    increasing distance; ties by id."""
    order = sorted((norm(sub(goal, p)), i) for i, p in positions)
    n = len(order)
    return {i: (1 if rank == 0 else n + 1 - rank) for rank, (_, i) in enumerate(order)}


def without(assignment, lost):
    """The assignment after `lost` left: slots stay empty, a lost leader is
    replaced by the highest attribute."""
    kept = {i: a for i, a in assignment.items() if i not in lost}
    if kept and 1 not in kept.values():
        heir = max(sorted(kept), key=lambda i: kept[i])
        kept[heir] = 1
    return dict(sorted(kept.items()))


def digest(assignment):
    """FNV-1a 64 over (id, attribute) as u32 little-endian, by id."""
    h = 0xCBF29CE484222325
    for i in sorted(assignment):
        for byte in i.to_bytes(4, "little") + assignment[i].to_bytes(4, "little"):
            h = ((h ^ byte) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def leader_of(assignment):
    return next((i for i, a in assignment.items() if a == 1), None)


class LosFollower:
    """One vehicle of an LOS swarm (the class `[python] class` names)."""

    def __init__(self, setup):
        s = setup.scenario
        los = s.get("los", {})
        self.id, self.dt = setup.id, setup.dt
        self.speed = float(s["speed"])
        self.gains = {
            "k0": los.get("k0", 0.05), "k_l": los.get("k_l", 2.0), "l_u": los.get("l_u", 0.01),
            "k_p": los.get("k_p", 1.0), "k_s": los.get("k_s", 0.01),
            "speed_law": los.get("speed_law", "signed"),
        }
        self.avoidance = los.get("avoidance", True)
        self.avoid_radius = los.get("avoid_radius", 0.8)
        self.goal_tolerance = los.get("goal_tolerance", 0.30)
        self.ignore_radius = los.get("ignore_radius", 1.0)
        self.formations = [
            {sl["attribute"]: (sl["distance"], math.radians(sl.get("yaw_deg", 0.0)),
                               math.radians(sl.get("pitch_deg", 0.0)))
             for sl in f["slots"]}
            for f in s.get("formations", [])
        ]
        names = [f["name"] for f in s.get("formations", [])]
        open_name = los.get("formation", "spread")
        self.open = names.index(open_name) if open_name in names else 0
        # The tail's obstacle flag matters only to a leader that has a
        # chokepoint formation to switch to (thesis 4.2): scans are taken
        # only then.
        self.scans = los.get("chokepoint_formation") is not None
        fixed = [v.get("attribute") for v in s["vehicles"]]
        self.fixed = dict(enumerate(fixed)) if all(a is not None for a in fixed) else None
        self.assignment, self.formation, self.goal_index = {}, self.open, 0
        self.done = self.holding = self.avoiding = self.sees_obstacle = False
        self.heading, self.tracking_error, self.sighting = None, 0.0, None
        self._digested = (None, 0)

    # -- the four calls --------------------------------------------------
    def observe(self, own, scan, neighbours, goals):
        if scan is None or not self.scans:
            return
        known = [b.position for b in neighbours.alive()]
        goal = goals[self.goal_index] if self.goal_index < len(goals) else None
        r = self.ignore_radius

        def near(q, p):
            dx, dy = q[0] - p[0], q[1] - p[1]
            return math.sqrt(dx * dx + dy * dy) <= r

        self.sees_obstacle = any(
            not any(near(q, p) for p in known) and not (goal is not None and near(q, goal))
            for q in scan.points()
        )

    def beacon(self, own):
        flags = 0
        for on, bit in ((self.sees_obstacle, OBSTACLE_SEEN), (self.done, DONE),
                        (self.holding, HOLDING), (self.avoiding, AVOIDING)):
            if on:
                flags |= bit
        b = Beacon(
            attribute=self.assignment.get(own.id, 0), formation=self.formation,
            goal_index=self.goal_index, flags=flags, leader_id=leader_of(self.assignment),
            assignment_hash=self.digest(), position=own.position,
            velocity=own.velocity, tracking_error=self.tracking_error,
        )
        if self.sighting is not None:
            b.reference, b.reference_velocity, b.reference_step = self.sighting
        return b

    def decide(self, own, neighbours, goals):
        self.holding = False
        if self.done or not goals:
            return (0.0, 0.0, 0.0)
        goal = goals[min(self.goal_index, len(goals) - 1)]
        self.keep_assignment_current(own, neighbours, goal)
        me, leader_id = self.assignment.get(own.id), leader_of(self.assignment)
        if me is None or leader_id is None:
            return (0.0, 0.0, 0.0)
        leader = self.find_leader(own, neighbours, leader_id)
        if leader is None:
            return (0.0, 0.0, 0.0)
        if norm(sub(goal, leader[0])) <= self.goal_tolerance:
            self.on_goal_reached(own, neighbours, goals)
            return (0.0, 0.0, 0.0)
        if me == 1:
            self.tracking_error = 0.0
            return scale(self.speed, try_normalize(sub(goal, own.position), 0.0) or (0.0, 0.0, 0.0))
        b = neighbours.get(leader_id) or self.relay_source(neighbours)
        if b is not None:
            self.formation = b.formation
        v = self.follower_command(own, me, leader, goal)
        return self.avoid(own, me, neighbours, v)

    def failure(self):
        return None

    def digest(self):
        """The assignment's digest, computed again only when it changed."""
        key = tuple(self.assignment.items())
        if key != self._digested[0]:
            self._digested = (key, digest(self.assignment))
        return self._digested[1]

    # -- as agent::los::method does it -------------------------------------
    def positions(self, own, neighbours):
        return [(own.id, own.position)] + [(b.id, b.position) for b in neighbours.alive()]

    def keep_assignment_current(self, own, neighbours, goal):
        if self.fixed is not None:
            self.assignment = {i: a for i, a in self.fixed.items() if not neighbours.is_lost(i)}
            return
        positions = self.positions(own, neighbours)
        ids = {i for i, _ in positions}
        if any(i not in self.assignment for i in ids):
            self.assignment = dict(sorted(assign_by_distance(positions, goal).items()))
            return
        lost = [i for i in self.assignment if i not in ids]
        if lost:
            self.assignment = without(self.assignment, lost)

    def on_goal_reached(self, own, neighbours, goals):
        self.goal_index += 1
        if self.goal_index >= len(goals):
            self.done = True
            return
        if self.fixed is None:
            positions = self.positions(own, neighbours)
            self.assignment = dict(sorted(assign_by_distance(positions, goals[self.goal_index]).items()))
        self.holding = True

    def find_leader(self, own, neighbours, leader_id):
        """The leader's position and velocity: heard, else the freshest
        sighting a neighbour relays, brought forward to now."""
        if leader_id == own.id:
            self.sighting = (own.position, own.velocity, own.step)
        elif neighbours.get(leader_id) is not None:
            b = neighbours.get(leader_id)
            self.sighting = (b.position, b.velocity, own.step)
        else:
            relayed = [b for b in neighbours.alive()
                       if b.leader_id == leader_id and b.reference_step is not None]
            best = None
            for b in relayed:
                if best is None or b.reference_step > best[2]:
                    best = (b.reference, b.reference_velocity, b.reference_step)
            self.sighting = best
        if self.sighting is None:
            return None
        p, v, step = self.sighting
        age = float(max(own.step - step, 0)) * self.dt
        return (add(p, scale(age, v)), v)

    def relay_source(self, neighbours):
        """The neighbour whose relayed sighting of the leader we took."""
        step = self.sighting[2] if self.sighting is not None else None
        return next((b for b in neighbours.alive() if b.reference_step == step), None)

    def follower_command(self, own, me, leader, goal):
        p_l, v_l = leader
        heading = (try_normalize(v_l, 1e-9) or try_normalize(sub(goal, p_l), 1e-9)
                   or self.heading or X)
        self.heading = heading
        formation = self.formations[self.formation] if self.formation < len(self.formations) else {}
        slot = formation.get(me)
        if slot is None:
            return (0.0, 0.0, 0.0)
        l = add(sub(p_l, own.position), slot_offset(slot, heading))  # eq. 3.8-3.9
        self.tracking_error = norm(l)
        return follower_velocity(l, v_l, heading, self.gains)

    def avoid(self, own, me, neighbours, v):
        self.avoiding = False
        if not self.avoidance:
            return v
        others = [(self.assignment[b.id], b.position, b.velocity)
                  for b in neighbours.alive() if b.id in self.assignment]
        y = yield_velocity(me, own.position, others, self.avoid_radius)
        if y is None:
            return v
        self.avoiding = True
        return y


assert swarmpass.Beacon is Beacon

"""A potential-field follower, a small method of this project's own (not
the thesis's): each follower is pulled towards its slot behind the leader
and pushed away from every neighbour closer than `repel_m`; the leader
flies straight to each goal. Where LOS steers along a look-ahead line
(eqs. 3.10-3.14) and yields by rank (eqs. 3.15-3.16), this one sums two
forces and caps the speed, so nobody outranks anybody.

Settings (`[python] settings`): `attract` (1/s, default 1.5), `repel`
(m/s at contact, default 1.0), `repel_m` (default 0.8), `max_speed` (m/s,
default twice the scenario's speed). Slots are the scenario's open
formation (`[los] formation`), by attribute, as LOS ranks them."""

import math

from swarmpass import DONE, Beacon

import los_follower as los


class PotentialField:
    def __init__(self, setup):
        s, cfg = setup.scenario, setup.settings
        self.speed = float(s["speed"])
        self.attract = cfg.get("attract", 1.5)
        self.repel = cfg.get("repel", 1.0)
        self.repel_m = cfg.get("repel_m", 0.8)
        self.max_speed = cfg.get("max_speed", 2.0 * self.speed)
        self.tolerance = s.get("los", {}).get("goal_tolerance", 0.30)
        self.ranks = los.LosFollower(setup)  # attributes, slots, the goal index
        self.scans = False

    def observe(self, own, scan, neighbours, goals):
        pass

    def beacon(self, own):
        b = self.ranks.beacon(own)
        b.flags &= DONE
        return b

    def decide(self, own, neighbours, goals):
        r = self.ranks
        if r.done or not goals:
            return (0.0, 0.0, 0.0)
        goal = goals[min(r.goal_index, len(goals) - 1)]
        r.keep_assignment_current(own, neighbours, goal)
        me, leader_id = r.assignment.get(own.id), los.leader_of(r.assignment)
        leader = None if leader_id is None else r.find_leader(own, neighbours, leader_id)
        if me is None or leader is None:
            return (0.0, 0.0, 0.0)
        if los.norm(los.sub(goal, leader[0])) <= self.tolerance:
            r.on_goal_reached(own, neighbours, goals)
            return (0.0, 0.0, 0.0)
        if me == 1:
            to = los.try_normalize(los.sub(goal, own.position), 1e-9) or (0.0, 0.0, 0.0)
            return los.scale(self.speed, to)
        return self.field(own, me, leader, goal, neighbours)

    def field(self, own, me, leader, goal, neighbours):
        p_l, v_l = leader
        heading = los.try_normalize(v_l, 1e-9) or los.try_normalize(los.sub(goal, p_l), 1e-9) or los.X
        slot = self.ranks.formations[self.ranks.open].get(me)
        target = p_l if slot is None else los.add(p_l, los.slot_offset(slot, heading))
        error = los.sub(target, own.position)
        self.ranks.tracking_error = los.norm(error)
        # Pulled to the slot (and carried at the leader's velocity) ...
        v = los.add(v_l, los.scale(self.attract, error))
        # ... pushed off every neighbour within repel_m, harder the closer.
        for b in neighbours.alive():
            away = los.horizontal(los.sub(own.position, b.position))
            d = los.norm(away)
            if 1e-9 < d < self.repel_m:
                v = los.add(v, los.scale(self.repel * (self.repel_m - d) / (self.repel_m * d), away))
        n = los.norm(v)
        return v if n <= self.max_speed else los.scale(self.max_speed / n, v)

    def failure(self):
        return None

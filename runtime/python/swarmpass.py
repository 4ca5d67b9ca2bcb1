"""swarmpass: the types a Python swarm method sees, and the runner that
flies it inside one agent.

A method is a class. Each vehicle's agent starts one Python process that
makes one instance, ``MyMethod(setup)``, and calls it every step k:

* ``observe(own, scan, neighbours, goals)``: first; ``scan`` is a
  ``Scan`` on a scan step of a vehicle with a LiDAR, else ``None``;
  ``neighbours`` holds their beacons of step k-1.
* ``beacon(own) -> Beacon``: what this vehicle broadcasts at step k.
* ``decide(own, neighbours, goals) -> (vx, vy, vz)``: once every living
  neighbour's beacon of step k is in (lock-step); the velocity setpoint,
  m/s, three finite numbers.
* ``failure() -> str | None``: after each step; a string ends the run
  with it as the reason.

An instance whose ``scans`` attribute is False after ``__init__`` is sent
no scans (``scan`` is always None): decoding a LiDAR scan every step costs
CPU a method that does not look at it need not spend.

Positions and velocities are 3-tuples of floats (x, y, z), metres and
m/s, in the world frame (z up). Everything is plain Python (numpy is
never needed). Nothing here reads a clock or draws a random number: in
lock-step a run is reproduced to the byte.

Run by the agent as ``python3 -c <this file> serve FILE CLASS SCENARIO``
(the scenario's path only names whose child it is); by
``orchestrator check`` as ``... check FILE CLASS``. Importable as a
module too (``PYTHONPATH=runtime/python``) for a method's own tests.
"""

import json
import math
import os
import struct
import sys
import traceback

# Beacon.flags bits (shared::msg::BeaconFlags).
OBSTACLE_SEEN = 1
DONE = 1 << 1
HOLDING = 1 << 2
FAILED = 1 << 3
FORMATION_COMPLETE = 1 << 4
PATH_BLOCKED = 1 << 5
AVOIDING = 1 << 6
# What a method may set; the protocol owns the others.
METHOD_FLAGS = (
    OBSTACLE_SEEN | DONE | HOLDING | FAILED | FORMATION_COMPLETE | PATH_BLOCKED | AVOIDING
)
# `Beacon.reference_step` and `leader_id` when there is none.
NO_STEP = (1 << 64) - 1
NO_ID = (1 << 32) - 1
REQUIRED = ("observe", "beacon", "decide", "failure")


class Own:
    """This vehicle at step k, from its own state: ``id``, ``step``,
    ``position``, ``velocity`` (3-tuples) and ``yaw`` (rad)."""

    __slots__ = ("id", "step", "position", "velocity", "yaw")

    def __init__(self, id, step, position, velocity, yaw):
        self.id, self.step = id, step
        self.position, self.velocity, self.yaw = position, velocity, yaw


class Scanner:
    """One planar LiDAR: beam k points along ``angles[k]`` (rad, world
    frame) from ``origin`` (x, y) and returned ``ranges[k]`` metres;
    ``ranges[k] >= max_range`` means no return."""

    __slots__ = ("origin", "first", "fov", "max_range", "ranges")

    def __init__(self, origin, first, fov, max_range, ranges):
        self.origin, self.first, self.fov = origin, first, fov
        self.max_range, self.ranges = max_range, ranges

    @property
    def angles(self):
        n = len(self.ranges)
        return [self.first + k * self.fov / n for k in range(n)]

    def points(self):
        """Every return as a world point (x, y), beam order."""
        (ox, oy), n, out = self.origin, len(self.ranges), []
        for k, r in enumerate(self.ranges):
            if r < self.max_range and math.isfinite(r):
                a = self.first + k * self.fov / n
                out.append((ox + r * math.cos(a), oy + r * math.sin(a)))
        return out


class Scan:
    """A scan of this vehicle's LiDAR: ``scanners`` (front, back)."""

    __slots__ = ("scanners",)

    def __init__(self, scanners):
        self.scanners = scanners

    def points(self):
        """Every return of every scanner as a world point (x, y)."""
        return [p for s in self.scanners for p in s.points()]


class Beacon:
    """What a vehicle broadcasts each step (shared::msg::Beacon). A method
    fills what it uses; ``id`` and ``step`` are the protocol's.

    ``attribute`` (LOS: 1 leads, 0: none yet), ``formation`` and
    ``goal_index`` (indices into the scenario's lists), ``flags`` (the
    bits above), ``leader_id`` (or None), ``assignment_hash`` (u64),
    ``position``, ``velocity``, ``tracking_error`` (m), ``reference``,
    ``reference_velocity``, ``reference_step`` (or None): a point the
    method shares, ``scale``, ``gap_m`` (inf: none measured)."""

    __slots__ = (
        "id", "step", "attribute", "formation", "goal_index", "flags", "leader_id",
        "assignment_hash", "position", "velocity", "tracking_error", "reference",
        "reference_velocity", "reference_step", "relabel_step", "reference_heading",
        "scale", "gap_m", "needed_m", "offset_m", "failure", "discarded",
    )

    def __init__(self, **fields):
        self.id = self.step = 0
        self.attribute = self.formation = self.goal_index = self.flags = 0
        self.leader_id = None
        self.assignment_hash = 0
        self.position = self.velocity = (0.0, 0.0, 0.0)
        self.tracking_error = 0.0
        self.reference = self.reference_velocity = (0.0, 0.0, 0.0)
        self.reference_step = None
        self.relabel_step = 0
        self.reference_heading = 0.0
        self.scale = 1.0
        self.gap_m = math.inf
        self.needed_m = self.offset_m = 0.0
        self.failure = self.discarded = 0
        for k, v in fields.items():
            setattr(self, k, v)

    def __repr__(self):
        return "Beacon(%s)" % ", ".join("%s=%r" % (k, getattr(self, k)) for k in self.__slots__)


class Neighbours:
    """What this vehicle knows of its neighbours: ``beacons`` maps each
    living neighbour's id to its latest beacon (in id order), ``lost`` the
    ids of those known gone. The beacons are read-only: one beacon object
    serves every call that sees it."""

    __slots__ = ("beacons", "lost")

    def __init__(self, beacons, lost):
        self.beacons, self.lost = beacons, lost

    def get(self, id):
        return self.beacons.get(id)

    def alive(self):
        return self.beacons.values()

    def is_lost(self, id):
        return id in self.lost


class Setup:
    """What an instance is made with: ``id``, ``settings`` (the scenario's
    ``[python] settings``), ``scenario`` (the whole scenario file as a
    dict, as written), ``dt`` (s), ``clock`` ('lockstep' or 'realtime'),
    ``neighbours`` (the ids it hears)."""

    __slots__ = ("id", "settings", "scenario", "dt", "clock", "neighbours")

    def __init__(self, id, settings, scenario, dt, clock="lockstep", neighbours=()):
        self.id, self.settings, self.scenario = id, settings, scenario
        self.dt, self.clock, self.neighbours = dt, clock, tuple(neighbours)


# ---- the frames between the agent and this runner (little-endian) -------
# A frame is kind (u8), length (u32), payload.
HEADER = struct.Struct("<BI")
OWN = struct.Struct("<IQ3d3dd")
BEACON = struct.Struct("<IQIIIIIQ3d3dd3d3dQQdddddII")
SCANNER = struct.Struct("<3d")
SCAN_HEAD = struct.Struct("<If")
COUNT = struct.Struct("<I")
VELOCITY = struct.Struct("<3d")
INIT, OBSERVE, DECIDE = 1, 2, 3
READY, BEACON_REPLY, COMMAND_REPLY, ERROR_REPLY = 10, 11, 12, 13


class Refused(Exception):
    """A value the method returned that the agent cannot fly."""


def _beacon_from(fields):
    (id, step, attribute, formation, goal_index, flags, leader, hash_, px, py, pz,
     vx, vy, vz, tracking, rx, ry, rz, rvx, rvy, rvz, ref_step, relabel, heading,
     scale, gap, needed, offset, failure, discarded) = fields
    b = Beacon.__new__(Beacon)
    b.id, b.step, b.attribute, b.formation, b.goal_index = id, step, attribute, formation, goal_index
    b.flags, b.assignment_hash = flags, hash_
    b.leader_id = None if leader == NO_ID else leader
    b.position, b.velocity, b.tracking_error = (px, py, pz), (vx, vy, vz), tracking
    b.reference, b.reference_velocity = (rx, ry, rz), (rvx, rvy, rvz)
    b.reference_step = None if ref_step == NO_STEP else ref_step
    b.relabel_step, b.reference_heading, b.scale = relabel, heading, scale
    b.gap_m, b.needed_m, b.offset_m, b.failure, b.discarded = gap, needed, offset, failure, discarded
    return b


def _vec(v, what):
    try:
        x, y, z = v
        out = (float(x), float(y), float(z))
    except (TypeError, ValueError):
        raise Refused("%s: %s, not 3 numbers" % (what, type(v).__name__)) from None
    if not (math.isfinite(out[0]) and math.isfinite(out[1]) and math.isfinite(out[2])):
        raise Refused("%s: not finite %r" % (what, out))
    return out


def _int(v, what, top):
    if type(v) is int and 0 <= v <= top:
        return v
    if isinstance(v, bool) or not isinstance(v, int):
        try:
            if v == int(v):
                v = int(v)
            else:
                raise ValueError
        except (TypeError, ValueError, OverflowError):
            raise Refused("%s: %s, not a whole number" % (what, type(v).__name__)) from None
    if not 0 <= v <= top:
        raise Refused("%s: %d, out of 0..%d" % (what, v, top))
    return v


def _real(v, what, inf_ok=False):
    if type(v) is float and math.isfinite(v):
        return v
    try:
        v = float(v)
    except (TypeError, ValueError):
        raise Refused("%s: %s, not a number" % (what, type(v).__name__)) from None
    if math.isnan(v) or (math.isinf(v) and not inf_ok):
        raise Refused("%s: not finite %r" % (what, v))
    return v


def pack_beacon(b):
    """The beacon a method returned as the agent reads it; Refused if a
    field is of the wrong type, out of range or not finite."""
    if not isinstance(b, Beacon):
        raise Refused("a %s, not a swarmpass.Beacon" % type(b).__name__)
    u32, u64 = (1 << 32) - 1, (1 << 64) - 1
    flags = _int(b.flags, "beacon.flags", u32)
    if flags & ~METHOD_FLAGS:
        raise Refused("beacon.flags: bits %#x that are not a method's" % (flags & ~METHOD_FLAGS))
    leader = NO_ID if b.leader_id is None else _int(b.leader_id, "beacon.leader_id", u32 - 1)
    ref_step = NO_STEP if b.reference_step is None else _int(b.reference_step, "beacon.reference_step", u64 - 1)
    return BEACON.pack(
        0, 0, _int(b.attribute, "beacon.attribute", u32), _int(b.formation, "beacon.formation", u32),
        _int(b.goal_index, "beacon.goal_index", u32), flags, leader,
        _int(b.assignment_hash, "beacon.assignment_hash", u64),
        *_vec(b.position, "beacon.position"), *_vec(b.velocity, "beacon.velocity"),
        _real(b.tracking_error, "beacon.tracking_error"),
        *_vec(b.reference, "beacon.reference"), *_vec(b.reference_velocity, "beacon.reference_velocity"),
        ref_step, _int(b.relabel_step, "beacon.relabel_step", u64),
        _real(b.reference_heading, "beacon.reference_heading"), _real(b.scale, "beacon.scale"),
        _real(b.gap_m, "beacon.gap_m", inf_ok=True), _real(b.needed_m, "beacon.needed_m"),
        _real(b.offset_m, "beacon.offset_m"), _int(b.failure, "beacon.failure", u32), 0,
    )


class Decoder:
    """Reads the agent's frames into the types above."""

    def __init__(self):
        self.goals_bytes, self.goals = None, []
        # Each neighbour's last record and its Beacon: decide(k-1) and
        # observe(k) see the same beacons, decoded once.
        self.seen = {}

    def own(self, buf, at):
        id, step, px, py, pz, vx, vy, vz, yaw = OWN.unpack_from(buf, at)
        return Own(id, step, (px, py, pz), (vx, vy, vz), yaw), at + OWN.size

    def scan(self, buf, at):
        present = buf[at]
        at += 1
        if not present:
            return None, at
        beams, max_range = SCAN_HEAD.unpack_from(buf, at)
        at += SCAN_HEAD.size
        scanners = []
        for _ in range(2):
            ox, oy, first = SCANNER.unpack_from(buf, at)
            fov = struct.unpack_from("<d", buf, at + SCANNER.size)[0]
            at += SCANNER.size + 8
            ranges = struct.unpack_from("<%df" % beams, buf, at)
            at += 4 * beams
            scanners.append(Scanner((ox, oy), first, fov, max_range, ranges))
        return Scan(scanners), at

    def neighbours(self, buf, at):
        (n,) = COUNT.unpack_from(buf, at)
        at += 4
        beacons, seen, size = {}, self.seen, BEACON.size
        for _ in range(n):
            raw = bytes(buf[at:at + size])
            (id,) = COUNT.unpack_from(raw)
            held = seen.get(id)
            if held is not None and held[0] == raw:
                b = held[1]
            else:
                b = _beacon_from(BEACON.unpack(raw))
                seen[id] = (raw, b)
            beacons[id] = b
            at += size
        (m,) = COUNT.unpack_from(buf, at)
        at += 4
        lost = frozenset(struct.unpack_from("<%dI" % m, buf, at))
        return Neighbours(beacons, lost), at + 4 * m

    def goals_at(self, buf, at):
        (n,) = COUNT.unpack_from(buf, at)
        end = at + 4 + 24 * n
        raw = bytes(buf[at:end])
        if raw != self.goals_bytes:
            flat = struct.unpack_from("<%dd" % (3 * n), buf, at + 4)
            self.goals_bytes = raw
            self.goals = [tuple(flat[3 * i:3 * i + 3]) for i in range(n)]
        return self.goals, end


def _where(code):
    return "%s:%d" % (os.path.basename(code.co_filename), code.co_firstlineno)


def _raised(call, e, source):
    """An exception's words: its type and the line of the method's source
    it came from (else the innermost line), and the traceback."""
    frames = [f for f in traceback.extract_tb(e.__traceback__) if f.filename != "<string>"]
    mine = [f for f in frames if os.path.abspath(f.filename) == source]
    at = (mine or frames or [None])[-1]
    where = "%s:%d" % (os.path.basename(at.filename), at.lineno) if at else call
    # The runner's own frames (`<string>`) are left out of the traceback.
    tb = "Traceback (most recent call last):\n%s%s" % (
        "".join(traceback.StackSummary.from_list(frames).format()),
        "".join(traceback.format_exception_only(type(e), e)),
    )
    return {"words": "raised %s at %s" % (type(e).__name__, where), "detail": tb}


class Runner:
    def __init__(self, source, cls, inp, out):
        self.source, self.cls, self.inp, self.out = source, cls, inp, out
        self.decode, self.method = Decoder(), None

    def read(self):
        head = self.inp.read(HEADER.size)
        if len(head) < HEADER.size:
            return None, None
        kind, n = HEADER.unpack(head)
        body = self.inp.read(n)
        return kind, body

    def send(self, kind, payload):
        self.out.write(HEADER.pack(kind, len(payload)) + payload)
        self.out.flush()

    def call(self, name, *args):
        """Calls the method's `name`; an exception becomes the agent's
        words and ends this runner."""
        try:
            return getattr(self.method, name)(*args)
        except Exception as e:  # noqa: BLE001 - every exception is the method's failure
            self.fail(_raised(name, e, self.source))

    def refuse(self, name, why):
        fn = getattr(type(self.method), name, None)
        where = _where(fn.__code__) if hasattr(fn, "__code__") else name
        words = "%s() returned %s (%s)" % (name, why, where)
        self.fail({"words": words, "detail": "refused: %s\n" % words})

    def fail(self, err):
        sys.stderr.write(err["detail"])
        sys.stderr.flush()
        self.send(ERROR_REPLY, json.dumps(err).encode())
        sys.exit(1)

    def init(self, body):
        setup = json.loads(body.decode())
        try:
            self.method = self.cls(Setup(**setup))
        except Exception as e:  # noqa: BLE001
            self.fail(_raised("__init__", e, self.source))
        # A method that sets `scans = False` is sent no scans: decoding
        # 2 x 684 ranges a step is CPU for nothing (scan is then None).
        self.send(READY, struct.pack("<B", bool(getattr(self.method, "scans", True))))

    def observe(self, buf):
        d = self.decode
        own, at = d.own(buf, 0)
        scan, at = d.scan(buf, at)
        neighbours, at = d.neighbours(buf, at)
        goals, _ = d.goals_at(buf, at)
        self.call("observe", own, scan, neighbours, goals)
        b = self.call("beacon", own)
        try:
            payload = pack_beacon(b)
        except Refused as e:
            self.refuse("beacon", str(e))
        self.send(BEACON_REPLY, payload)

    def decide(self, buf):
        d = self.decode
        own, at = d.own(buf, 0)
        neighbours, at = d.neighbours(buf, at)
        goals, _ = d.goals_at(buf, at)
        v = self.call("decide", own, neighbours, goals)
        try:
            v = _vec(v, "a velocity")
        except Refused as e:
            self.refuse("decide", str(e))
        why = self.call("failure")
        if why is not None and not isinstance(why, str):
            self.refuse("failure", "a %s, not a str or None" % type(why).__name__)
        text = b"" if why is None else why.encode()
        self.send(COMMAND_REPLY, VELOCITY.pack(*v) + struct.pack("<B", why is not None) + text)

    def serve(self):
        handlers = {INIT: self.init, OBSERVE: self.observe, DECIDE: self.decide}
        while True:
            kind, body = self.read()
            if kind is None:
                return
            handlers[kind](body)


def load(source, name):
    """The class `name` of file `source`, loaded as a module named after
    the file; SyntaxError and ImportError propagate."""
    import importlib.util

    sys.modules.setdefault("swarmpass", sys.modules[__name__])
    sys.path.insert(0, os.path.dirname(source))
    mod_name = os.path.splitext(os.path.basename(source))[0]
    spec = importlib.util.spec_from_file_location(mod_name, source)
    module = importlib.util.module_from_spec(spec)
    sys.modules[mod_name] = module
    spec.loader.exec_module(module)
    return getattr(module, name, None)


def check(source, name):
    """One line on stdout: ok, or error<TAB>file|class<TAB>why."""
    def say(field, why):
        print("error\t%s\t%s" % (field, " ".join(why.split())))

    if sys.version_info < (3, 9):
        return say("file", "Python %d.%d is too old: 3.9 or newer" % sys.version_info[:2])
    try:
        cls = load(source, name)
    except SyntaxError as e:
        return say("file", "%s:%s: SyntaxError: %s" % (os.path.basename(e.filename or source), e.lineno, e.msg))
    except Exception as e:  # noqa: BLE001 - whatever importing it raised
        return say("file", "importing it %s" % _raised("import", e, source)["words"])
    if not isinstance(cls, type):
        return say("class", "%s defines no class %s" % (os.path.basename(source), name))
    where = "%s:%d" % (os.path.basename(source), _first_line(cls))
    missing = [m for m in REQUIRED if not callable(getattr(cls, m, None))]
    if missing:
        return say("class", "class %s (%s) has no %s: a method needs %s" % (
            name, where, ", ".join(missing), ", ".join(REQUIRED)))
    print("ok")


def _first_line(cls):
    import inspect

    try:
        return inspect.getsourcelines(cls)[1]
    except (OSError, TypeError):
        return 0


def main(argv):
    mode, source, name = argv[1], os.path.abspath(argv[2]), argv[3]
    if mode == "check":
        return check(source, name)
    # The frames own the pipes; the method's print() goes to the log.
    inp = os.fdopen(os.dup(0), "rb", buffering=1 << 16)
    out = os.fdopen(os.dup(1), "wb", buffering=1 << 16)
    os.dup2(2, 1)
    devnull = os.open(os.devnull, os.O_RDONLY)
    os.dup2(devnull, 0)
    sys.stdout = sys.stderr
    runner = Runner(source, None, inp, out)
    try:
        cls = load(source, name)
    except Exception as e:  # noqa: BLE001
        runner.fail(_raised("import", e, source))
    runner.cls = cls
    runner.serve()


if __name__ == "__main__":
    main(sys.argv)

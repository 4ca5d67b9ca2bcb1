"""The smallest Python method: every vehicle holds where it is and says
it is done. It answers the four calls and nothing more, so flying it
measures what the Python path itself costs (`orchestrator bench`,
"Python methods")."""

from swarmpass import DONE, Beacon


class Hover:
    def __init__(self, setup):
        self.scans = False  # it never looks at a scan: none is sent

    def observe(self, own, scan, neighbours, goals):
        pass

    def beacon(self, own):
        return Beacon(flags=DONE, position=own.position, velocity=own.velocity)

    def decide(self, own, neighbours, goals):
        return (0.0, 0.0, 0.0)

    def failure(self):
        return None

"""MAVLink routing between an autopilot's links, after ArduPilot's ``MAVLink_routing.cpp``.

- Every message teaches the router that its (system, component) is reachable on the link it came in.
- HEARTBEAT goes out on every other link except the links where that (system, component) has been
  heard: a component that is heard on a link no longer gets its own heartbeats forwarded back.
- ADSB_VEHICLE, RADIO and RADIO_STATUS are never forwarded (ADS-B has its own stream).
- A message with a target goes to the links where the target was heard; a broadcast to all other
  links where anything was heard. It is processed locally when it is for the autopilot or broadcast.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from mavlink_bridge.mav import mavlink2 as M

NEVER_FORWARDED = {
    M.MAVLINK_MSG_ID_ADSB_VEHICLE,
    M.MAVLINK_MSG_ID_RADIO,
    M.MAVLINK_MSG_ID_RADIO_STATUS,
}


def targets_of(msg) -> tuple[int, int]:
    """(target_system, target_component) of a message; -1 where the message has no such field."""
    names = getattr(msg, "fieldnames", ())
    ts = int(msg.target_system) if "target_system" in names else -1
    tc = int(msg.target_component) if "target_component" in names else -1
    return ts, tc


@dataclass
class Router:
    """The learned routes of one autopilot (``system_id``/``component_id`` is the autopilot itself)."""

    system_id: int = 1
    component_id: int = 1
    routes: set[tuple[int, int, int]] = field(default_factory=set)  # (sysid, compid, link)

    def reset(self) -> None:
        """Forget every route (a reboot)."""
        self.routes.clear()

    def learn(self, link: int, sysid: int, compid: int) -> None:
        """Remember that (sysid, compid) talks on ``link``."""
        if sysid == 0 or (sysid, compid) == (self.system_id, self.component_id):
            return
        self.routes.add((sysid, compid, link))

    def route(self, link: int, msg, n_links: int) -> tuple[list[int], bool]:
        """(links to forward ``msg`` to, whether the autopilot processes it itself)."""
        src, comp = msg.get_srcSystem(), msg.get_srcComponent()
        if (src, comp) == (self.system_id, self.component_id):
            return [], True  # our own message looped back
        self.learn(link, src, comp)
        mid = msg.get_msgId()
        if mid == M.MAVLINK_MSG_ID_HEARTBEAT:
            heard_on = {ch for s, c, ch in self.routes if (s, c) == (src, comp)}
            return [ch for ch in range(n_links) if ch != link and ch not in heard_on], True
        if mid in NEVER_FORWARDED:
            return [], True
        ts, tc = targets_of(msg)
        bsys, bcomp = ts in (0, -1), tc in (0, -1)
        match_sys = bsys or ts == self.system_id
        local = match_sys and (bcomp or tc == self.component_id)
        if local and not bsys and not bcomp:
            return [], True
        out: list[int] = []
        for s, c, ch in sorted(self.routes, key=lambda r: r[2]):
            if ch == link or ch in out:
                continue
            if bsys or (ts == s and (bcomp or tc == c or not match_sys)):
                out.append(ch)
        if not out and match_sys:
            local = True
        return out, local

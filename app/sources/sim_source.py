"""``sim:<scenario>``: frames, attitude, position and ground truth from the procedural simulator."""

from __future__ import annotations

from collections.abc import Iterator
from typing import TYPE_CHECKING

from app.errors import InputError
from app.sources.base import SourceInfo, SourceItem
from perception.types import Frame, Modality

if TYPE_CHECKING:
    from app.config import SourceConfig
    from sim_fixtures.sensor import AttitudeErrors


def attitude_errors_of(cfg: SourceConfig) -> AttitudeErrors | None:
    """The ``source.sim_attitude_*`` settings as :class:`AttitudeErrors` (None when all are 0)."""
    from sim_fixtures.sensor import AttitudeErrors

    e = AttitudeErrors(cfg.sim_attitude_latency_s, cfg.sim_attitude_rate_hz, cfg.sim_attitude_noise_deg)
    return None if e.exact else e


class SimSource:
    """Renders a scenario lazily, one modality, with the scenario's attitude and GT on every item."""

    def __init__(
        self,
        scenario: str,
        modality: Modality = "rgb",
        *,
        seed: int = 0,
        width: int = 360,
        height: int = 360,
        hfov: float = 0.6,
        duration_s: float | None = None,
        ir_image: str = "thermal",
        fps: float | None = None,
        attitude_errors: AttitudeErrors | None = None,
    ) -> None:
        from sim_fixtures.scenario import get_scenario

        try:
            self._sc = get_scenario(
                scenario, seed=seed, width=width, height=height, hfov=hfov, duration_s=duration_s, fps=fps
            )
        except ValueError as exc:
            raise InputError(f"sim:{scenario}: {exc}") from None
        if attitude_errors is not None:
            self._sc.attitude_errors = attitude_errors
        self._image_key = "rgb" if modality == "rgb" else ir_image
        self.flown = None  # app.sources.flown_source.FlownFrames once fly_from() was called
        self._modality: Modality = modality
        self.warnings: list[str] = []
        self.info = SourceInfo(
            name=f"sim:{self._sc.name}",
            modality=modality,
            fps=float(self._sc.fps),
            intrinsics=self._sc.intrinsics,
            live=False,
            num_frames=int(self._sc.num_frames),
            simulated=True,
            extra={"description": self._sc.description, "image": self._image_key},
        )

    @property
    def scenario(self):
        """The underlying :class:`sim_fixtures.scenario.Scenario`."""
        return self._sc

    def fly_from(
        self,
        att_buf,
        pos_buf,
        gimbal: str = "scenario",
        wait_s: float = 30.0,
        altitude: str = "follow",
        loop: bool = True,
    ) -> None:
        """Render from the autopilot link's attitude and position (buffers the MAVLink bridge fills)
        instead of the scenario's own camera motion; frames then come live, on the host clock."""
        import dataclasses

        from app.sources.flown_source import FlownFrames
        from sim_fixtures.flown import FlownScenario

        self.flown = FlownFrames(
            FlownScenario(self._sc, gimbal, altitude),  # type: ignore[arg-type]
            att_buf,
            pos_buf,
            image_key=self._image_key,
            modality=self._modality,
            source_id=self.info.name,
            warnings=self.warnings,
            wait_s=wait_s,
            loop=loop,
        )
        self.info = dataclasses.replace(
            self.info, live=True, extra={**self.info.extra, "flown_by_link": True}
        )

    def __iter__(self) -> Iterator[SourceItem]:
        if self.flown is not None:
            yield from self.flown
            return
        for f in self._sc.frames(modalities=(self._image_key,)):
            frame = Frame(
                image=f.images[self._image_key],
                timestamp=float(f.timestamp),
                seq=int(f.index),
                modality=self._modality,
                intrinsics=self._sc.intrinsics,
                source_id=self.info.name,
            )
            yield SourceItem(frame=frame, attitude=f.attitude, position=f.position, gt=list(f.gt))

    def close(self) -> None:
        """Nothing to release."""

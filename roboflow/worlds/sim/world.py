"""The sim world: the denotation of RoboFlow's operations on a simulated PR2.

``SimWorld.perform`` is ``[[o]](σ, ns)``: it performs the operation in the
simulator and answers the outcome. The configuration σ is the simulator's
state, which the world holds (one physics client per world); the interpreter
passes ``config`` through untouched.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from roboflow.lang import OpSite, Outcome, WorldFault, thaw
from roboflow.procedures.library import Action, Library, Location
from roboflow.procedures.operations import DetectParams, ManipulateParams

from . import checkpoint, collision, goals, live, manipulation, navigation, selection
from .perception import Camera, Detection, render
from .png import encode_png
from .robot import READY
from .scene import Faults, Scene, load_scene
from .sensor import SensorModel
from .simulation import Simulation


class SimWorld:
    """A world whose operations the simulated PR2 really performs."""

    def __init__(self, scene: Scene | str, seed: int = 0, library: Library | None = None,
                 *, gui: bool = False, perception_noise: str | float = "default",
                 grasp_slip: float | None = None, speed: float | None = None) -> None:
        """``perception_noise`` is the head camera's sensor model (see
        :meth:`SensorModel.parse`); ``grasp_slip`` overrides the scene's fault
        injection (a run option); ``speed`` holds the physics to that many
        simulated seconds a wall second, for watching (:class:`live.Pace`; none:
        as fast as it can)."""
        self.scene = load_scene(scene) if isinstance(scene, str) else scene
        if grasp_slip is not None:
            self.scene = self.scene.model_copy(update={"faults": Faults(grasp_slip=grasp_slip)})
        self.seed = seed
        self.library = add_scene_locations(library or Library(), self.scene)
        self.sim = Simulation(self.scene, seed, gui=gui)
        self.speed = speed
        if speed is not None:
            self.sim.pacer = live.Pace(self.sim, speed)
        self.scene = self.sim.scene  # as this seed placed it
        self.camera = Camera(self.sim, SensorModel.parse(perception_noise), seed)
        self._detections: list[Detection] = []
        self._seen_from = self._view()
        self.last_match: dict[str, str] = {}  # landmark -> the object it was matched to
        self.last_similarity: dict[str, float] = {}  # landmark -> how alike, when matched
        self.last_found: list[str] = []  # what fitted the last Detect, the one found first
        self.arm_map = collision.known_map(self.scene)
        self._wall_start = time.perf_counter()
        self.operations = 0

    def close(self) -> None:
        self.sim.close()

    @property
    def last_detections(self) -> list[Detection]:
        """What the head camera's last look showed (planning keeps using it after the
        head turns away: the robot remembers what it saw)."""
        return self._detections

    @last_detections.setter
    def last_detections(self, seen: list[Detection]) -> None:
        self._detections = seen
        self._seen_from = self._view()
        self.last_found = []  # names of the view before

    def _view(self) -> tuple[float, ...]:
        """Where the head camera looks from and to: the base pose and the head's angles."""
        return (*self.sim.robot.base_pose(), *self.sim.robot.head_angles())

    def _looks_where_it_saw(self) -> bool:
        """The base and the head where they were at the last look, within 2 cm and
        0.02 rad: about 6 pixels of the head image, so an outline still falls on
        what it outlines (the head's servos give by 6 mrad as an arm unfolds)."""
        return max(abs(a - b) for a, b in zip(self._view(), self._seen_from, strict=True)) < 0.02

    def __enter__(self) -> SimWorld:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- the denotation ---------------------------------------------------------------

    def perform(self, site: OpSite, config: Any) -> tuple[Any, str]:
        params = site.operation.params
        kind = site.operation.type
        self.operations += 1
        self.sim.before_operation(self.operations)
        if kind == "LookAt":
            self.look_at(params)
            return config, "success"
        if kind == "Navigate":
            return config, self.navigate(params)
        if kind == "Manipulate":
            return config, self.manipulate(params)
        if kind == "Detect":
            return config, self.detect(params)
        raise WorldFault(f"the simulated robot cannot perform {kind}")

    def preview(self, perform: Callable[[], str]) -> dict[str, Any]:
        """What ``perform`` (one operation, or a Call's run) would do here: it runs
        against a checkpoint of this world, which is then put back exactly
        (:mod:`.checkpoint`). Returns the outcome it answered with its reason, and
        the robot's trajectory: its joints 30 times a simulated second
        (:data:`live.PREVIEW_EVERY`), with the joints' names, and the base's path
        (x, y, yaw each centimetre or hundredth of a radian)."""
        sim = self.sim
        frames: list[dict[str, Any]] = []
        shown, pacer = sim.on_frame, sim.pacer  # the live view sees none of it,
        sim.pacer = None  # and it runs as fast as it can
        last = [sim.steps]

        def record() -> None:
            if sim.steps - last[0] >= live.PREVIEW_EVERY:
                last[0] = sim.steps
                frames.append(live.frame(sim))

        sim.on_frame = record
        start = sim.time
        try:
            with checkpoint.hypothetical(self):
                frames.append(live.frame(sim))
                outcome = perform()
                frames.append(live.frame(sim))
                took = sim.time - start
        finally:
            sim.on_frame, sim.pacer = shown, pacer
        names = live.joint_names(sim)
        base = [names.index(n) for n in ("base_x_joint", "base_y_joint", "base_yaw_joint")]
        path: list[list[float]] = []
        for f in frames:  # where the base goes: the frames' base joints, as it moves
            at = [f["joints"][i] for i in base]
            if not path or math.dist(at[:2], path[-1][:2]) > 0.01 \
                    or abs(at[2] - path[-1][2]) > 0.01:
                path.append(at)
        return {"outcome": str(outcome), "detail": getattr(outcome, "detail", None),
                "sim_seconds": round(took, 3), "joints": names, "frames": frames,
                "base_path": path}

    def look_at(self, params: Any) -> None:
        sim = self.sim
        if "pose" in params:
            pose = self.library.head_poses.get(params["pose"])
            if pose is None:
                raise WorldFault(f"the library has no head pose '{params['pose']}'")
            pan, tilt = pose.pan, pose.tilt
        elif "target" in params:
            local = sim.base_transform().actInv(np.array(params["target"], dtype=float))
            pan, tilt = sim.head.aim(local, sim.robot.torso_height)
        else:
            pan, tilt = float(params["pan"]), float(params["tilt"])
        sim.turn_head(pan, tilt)

    def navigate(self, params: Any) -> Outcome:
        if "location" in params:
            loc = self.library.locations.get(params["location"])
            if loc is None:
                raise WorldFault(f"neither the library nor the scene has a location "
                                 f"'{params['location']}'")
            x, y, yaw = loc.x, loc.y, loc.yaw
        else:
            x, y, yaw = float(params["x"]), float(params["y"]), float(params.get("yaw") or 0.0)
        stuck = self.tuck()
        if stuck is not None:
            return Outcome("failed", f"the arms could not be folded for driving: {stuck}",
                           "motion")
        why = navigation.navigate(self.sim, x, y, yaw)
        return Outcome("success") if why is None else Outcome("failed", why, "navigation")

    def manipulate(self, params: Any) -> Outcome:
        action = self.library.actions.get(params["action"])
        if action is None:
            raise WorldFault(f"the library has no action '{params['action']}'")
        given = ManipulateParams.model_validate(thaw(params))
        # the box's criteria for a landmark instead of those the action was saved with
        criteria = {**action.criteria, **given.criteria}
        unknown = sorted(set(given.criteria) - {lm.name for lm in action.landmarks})
        if unknown:
            raise WorldFault(f"action '{action.name}' has no landmark {', '.join(unknown)} "
                             f"for its criteria (it has: "
                             f"{', '.join(lm.name for lm in action.landmarks) or 'none'})")
        threshold = given.similarity
        self.last_detections = self.camera.look()
        x, y, _ = self.sim.robot.base_pose()
        found = manipulation.match(action.landmarks, self.last_detections, threshold, (x, y),
                                   criteria, self.sim.base_transform())
        matched = found.matched
        self.last_match = {} if matched is None else {
            lm.name: d.name for lm, d in zip(action.landmarks, matched, strict=True)}
        self.last_similarity = {} if matched is None else {
            lm.name: round(selection.similarity(lm, d), 3)
            for lm, d in zip(action.landmarks, matched, strict=True)}
        if matched is None:
            return Outcome("not_found", found.reason(action.landmarks, threshold), "perception")
        if action.poses and action.poses[0].gripper == "closed" \
                and not self.sim.robot.feels_held(action.arm):
            return Outcome("failed", "the hand holds nothing (it held something when the "
                                     "action was shown)", "grasp")
        plan = manipulation.plan(self.sim, action, matched, self.known(), self.last_detections)
        if isinstance(plan, str):
            plan = self._other_arm_aside(action, matched) or plan
        if isinstance(plan, str):
            return Outcome("unreachable", plan, "reach")
        failure = manipulation.execute(self.sim, plan, self.known(), self.camera.points)
        if failure is None and (action.effects or action.holding is not None):
            before = self.last_detections  # post-conditions: look again
            self.last_detections = self.camera.look()
            self.last_match = {}  # the names matched were those of the view before acting
            failure = manipulation.check_effects(
                action, plan, before, self.last_detections,
                self.sim.robot.feels_held(plan.side), self.sim.scene.drawers)
        if failure is not None:
            return Outcome("failed", failure[1], failure[0])
        return Outcome("success")

    def detect(self, params: Any) -> Outcome:
        """Look with the head camera as it points now, for an object that fits the
        description and the criteria; nothing moves. What fits is kept for the
        robot view's outlines (``last_found``), the one found first."""
        given = DetectParams.model_validate(thaw(params))
        self.last_detections = seen = self.camera.look()
        self.last_match = {}
        base = self.sim.base_transform()
        target = given.object
        scores = {d.name: selection.fit_score(target, d) for d in seen}
        others = selection.described_only(seen)
        fitting = [d for d in seen if scores[d.name] is not None
                   and selection.satisfied(given.where, d, others, base)]
        if given.rank is not None:
            fitting.sort(key=selection.rank_key(given.rank, base))
        else:
            fitting.sort(key=lambda d: -(scores[d.name] or 0.0))
        self.last_found = [d.name for d in fitting]
        if not fitting:
            alike = sum(1 for v in scores.values() if v is not None)
            what = "nothing seen" if not seen else \
                f"{len(seen)} seen, none fits the description" if not alike else \
                f"{alike} fit the description, none where the criteria ask"
            return Outcome("not_found", what, "perception")
        self.last_match = {"object": fitting[0].name}
        return Outcome("found")

    def _other_arm_aside(self, action: Action, matched: Sequence[Detection]
                         ) -> manipulation.Plan | None:
        """The action's plan after the idle arm stepped aside (:func:`manipulation.aside`),
        when its folded posture was what stood in the way; None when that would not
        help (tried in planning first, so the arms stay as they are) or the arms could
        not get there."""
        posture = manipulation.aside(self.sim, action.arm)
        if posture is None or isinstance(manipulation.plan(
                self.sim, action, matched, self.known(), self.last_detections, posture), str):
            return None
        idle = manipulation.other(action.arm)
        # the left arm folds under the right: a folded arm in use comes out first
        first = [action.arm] if manipulation.is_tucked(self.sim, action.arm) else []
        for side in (*first, idle):
            if manipulation.reach(self.sim, side, np.array(READY[side]), self.known()):
                return None
        found = manipulation.plan(self.sim, action, matched, self.known(), self.last_detections)
        return None if isinstance(found, str) else found

    def known(self) -> list[collision.Thing]:
        """What the robot knows around it, for its arms: the map, the drawers
        where their handles were seen, and what it saw last."""
        return self.arm_map + collision.perceived(self.scene, self.last_detections)

    def tuck(self) -> str | None:
        """Fold both arms for driving (only those that are not folded already);
        None when done, else why not."""
        for side in "rl":
            stuck = manipulation.tuck(self.sim, side, self.known())
            if stuck is not None:
                return f"{'right' if side == 'r' else 'left'} arm: {stuck}"
        return None

    # -- reports -----------------------------------------------------------------------

    def camera_png(self, view: str = "head", width: int = 320, height: int = 240) -> bytes:
        """The head camera (``head``) or a third-person view (``overview``) as PNG."""
        if view not in ("head", "overview"):
            raise ValueError(f"no view '{view}': use head or overview")
        frame = render(self.sim, width, height, overview=view == "overview")
        return encode_png(frame.rgb)

    def goal_reached(self) -> bool | None:
        """Whether the scene's goal holds now (None: the scene has none)."""
        return goals.reached(self.sim, self.sim.scene.goal)

    def final_fields(self) -> dict[str, Any]:
        """What the sim world adds to the trace's final record."""
        out: dict[str, Any] = {}
        goal = self.goal_reached()
        if goal is not None:
            out["goal"] = goal
        out["sim_time"] = round(self.sim.time, 4)
        out["wall_time"] = round(time.perf_counter() - self._wall_start, 3)
        return out

    def summary(self) -> dict[str, Any]:
        """The robot's state for debuggers: base pose, head, hands, and the last
        detections while the camera looks where they were seen (drawn on the head
        image, they would outline nothing once the base or the head moved)."""
        sim = self.sim
        current = self._looks_where_it_saw()
        x, y, yaw = sim.robot.base_pose()
        pan, tilt = sim.robot.head_angles()
        return {
            "base": {"x": round(x, 4), "y": round(y, 4), "yaw": round(yaw, 4)},
            "head": {"pan": round(pan, 4), "tilt": round(tilt, 4)},
            "holding": {s: (b.name if (b := sim.held(s)) else None) for s in "rl"},
            "detections": [d.to_json() for d in self.last_detections] if current else [],
            "matched": dict(self.last_match) if current else {},
            "similarity": {k: v for k, v in self.last_similarity.items() if k in self.last_match}
            if current else {},
            "found": list(self.last_found) if current else [],
            "sim_time": round(sim.time, 4),
            "speed": self.speed,
        }


def add_scene_locations(library: Library, scene: Scene) -> Library:
    """The library with the scene's named places added (the library's own win)."""
    for name, (x, y, yaw) in scene.locations.items():
        library.locations.setdefault(name, Location(name=name, x=x, y=y, yaw=yaw))
    return library

"""One participant's replay: their stories, dialogue by dialogue, through NICO's whole chain.

For each dialogue (paper, section III-B): the participant's clip goes through
:class:`affect.empathy.EmpathyChain`: perception (the MCCNN's 300-d features per 0.5 s window),
the Perception GWR, the participant's affective memory and the robot's mood toward them, and
the actor, which turns the mood into a face (with exploration noise while the training story is
told). The head renders it (and NICO's physical face shows it too, with ``--robot-face``:
:mod:`nicosim.replay.mirror`), the participant rates it (their rating is the reward) and the
annotators judge it. Each rated training interaction goes into the participant's online replay
buffer and the agent, which starts from the pre-trained actor, is trained from it at once.

The evaluation story is only rated. The pre-trained actor's face for the same mood (the
``baseline``, kept as ``faces/*-pretrained.png``) is rated too, by the same participant and
annotators, so the two actors are compared on exactly the same moods; a person rates the two
blind (:mod:`nicosim.replay.rating`); the robot shows only NICO's own face. Each dialogue is one
:class:`~nicosim.replay.log.DialogueRow`. A dialogue whose clip is missing or unreadable is logged
as ``skipped`` with the reason, and the story goes on with the face unchanged.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from affect.emotions import EMOTIONS
from affect.empathy import EmpathyChain
from affect.expression.appropriateness import AppropriatenessOracle
from affect.expression.ddpg import DDPG
from affect.expression.layout import preset
from affect.expression.rehearsal import pretraining_experience
from affect.expression.replay_buffer import ReplayBuffer
from affect.intrinsic import AffectState, IntrinsicEmotions, PerceptionMemory
from affect.io import save_npz
from affect.media import MediaError
from affect.perception.encoder import Encoding, Perception
from affect.perception.face_crops import NoFaceError
from nicosim.cache.perception import ClipEncoder, PerceptionCache
from nicosim.eyes.sensing import SIGHT_FORMAT, SIGHT_VERSION, EyeSensing, Sight
from nicosim.head import NicoHead
from nicosim.participants.profile import SyntheticUser
from nicosim.participants.recordings import Recording, Recordings
from nicosim.participants.story import Dialogue, Story
from nicosim.render import write_png
from nicosim.replay.conditions import BEHAVIOURS, Behaviour, FaceInput
from nicosim.replay.config import Learner
from nicosim.replay.log import (
    FACES_DIR,
    LOG_JSONL,
    PHASES,
    SIGHTS_DIR,
    DialogueRow,
    Phase,
    code_of,
    face_path,
    write_log,
)
from nicosim.replay.mirror import Mirror
from nicosim.replay.raters import Annotators, Rater
from nicosim.replay.rating import learn, rate
from nicosim.replay.record import (
    DialogueRecord,
    Face,
    Felt,
    Perceived,
    Seen,
    SkippedDialogue,
    Take,
)
from nicosim.replay.state import ParticipantState

__all__ = ["Learner", "Session"]


@dataclass
class _Models:
    """What a session runs for one participant (made once, at its start or its resume)."""

    chain: EmpathyChain
    intrinsic: IntrinsicEmotions
    agent: DDPG
    buffer: ReplayBuffer
    baseline: DDPG
    head: NicoHead
    rehearsal: ReplayBuffer | None = None
    """The pre-training's experience the online updates replay (learning conditions)."""


@dataclass
class Session:
    """Everything one participant's replay needs (built in the process that runs it)."""

    user: SyntheticUser
    stories: tuple[Story, Story]
    perception: Perception
    perception_gwr: PerceptionMemory
    pretrained: Path
    recordings: Recordings
    participant: Rater
    oracle: AppropriatenessOracle
    annotators: Annotators
    learner: Learner
    folder: Path
    state: ParticipantState
    face_size: tuple[int, int] = (320, 240)
    on_dialogue: Callable[[DialogueRow], None] | None = None
    behaviour: Behaviour = BEHAVIOURS["full"]
    """What NICO runs with (the condition's, :mod:`nicosim.replay.conditions`)."""
    perception_cache: ClipEncoder | None = None
    """Where clips already perceived (in another run of a study, or on a live participant's
    upload) are found, or None."""
    mirror: Mirror = field(default_factory=lambda: Mirror(None))
    """Shows each face on NICO's physical face too (see :mod:`nicosim.replay.mirror`)."""
    eyes: EyeSensing | None = None
    """With ``--sensing eyes``: the eye that sees the clips (through :attr:`perception_cache`
    when it is a :class:`PerceptionCache`), else None (the clips' own frames)."""
    rows: list[DialogueRow] = field(default_factory=list)

    def plan(self) -> list[tuple[Phase, int, Dialogue]]:
        """(phase, index, dialogue) of every dialogue, in order."""
        pairs = zip(PHASES, self.stories, strict=True)
        return [(p, i, d) for p, story in pairs for i, d in enumerate(story.dialogues)]

    def run(self, resume: bool) -> list[DialogueRow]:
        """Tell both stories (continuing a saved state with ``resume``); return the log rows."""
        done, intrinsic, agent, buffer = self._start(resume)
        chain = EmpathyChain(self.perception, self.perception_gwr, agent, intrinsic.config)
        journal = self.state.ratings()
        (self.folder / FACES_DIR).mkdir(parents=True, exist_ok=True)
        if self.eyes is not None:
            (self.folder / SIGHTS_DIR).mkdir(exist_ok=True)
        with NicoHead() as head:
            baseline = DDPG.load(self.pretrained)
            m = _Models(chain, intrinsic, agent, buffer, baseline, head, self._rehearsal())
            self._warm_up(head, intrinsic)
            for step, (phase, index, dialogue) in enumerate(self.plan()):
                if step < done:
                    continue
                record = self._dialogue(step, phase, index, dialogue, m, journal)
                self.rows.append(record.to_json())
                self.state.save(step + 1, self.rows, intrinsic, agent, buffer)
                write_log(self.folder / LOG_JSONL, self.rows)
                if self.on_dialogue is not None:
                    self.on_dialogue(self.rows[-1])
        return self.rows

    def _start(self, resume: bool) -> tuple[int, IntrinsicEmotions, DDPG, ReplayBuffer]:
        """The saved state (``resume``), else a participant NICO has not met."""
        if resume and self.state.exists():
            snap = self.state.load(self.perception_gwr)
            self.rows = snap.rows
            return snap.done, snap.intrinsic, snap.agent, snap.buffer
        self.rows = []
        agent = DDPG.load(self.pretrained)
        seed = [self.user.seed, int(self.user.pid.lstrip("P") or 0)]
        config = self.behaviour.intrinsic()
        intrinsic = EmpathyChain(self.perception, self.perception_gwr, agent, config).new_user(
            np.random.default_rng(seed)
        )
        return 0, intrinsic, agent, ReplayBuffer(self.learner.buffer_size)

    def _rehearsal(self) -> ReplayBuffer | None:
        """The pre-training's experience a learning condition replays (only read, so a
        resumed session has the same)."""
        if not self.behaviour.learns or not self.learner.rehearsal:
            return None
        return pretraining_experience(self.pretrained)

    def _warm_up(self, head: NicoHead, intrinsic: IntrinsicEmotions) -> None:
        """Pay the one-off costs (GL context, compiled GWR kernels) before the first dialogue,
        so they do not count as the robot's response time; the participant's state is not
        touched."""
        head.set_expression(self._face())
        head.render("front", *self.face_size)
        self.mirror.show(self._face(), f"{self.user.pid}, the story's start")
        scratch = IntrinsicEmotions(self.perception_gwr, intrinsic.config, seed=0)
        scratch.interact(self.perception_gwr.gwr.weights[:2])

    def _face(self) -> np.ndarray:
        return code_of(self.rows[-1]) if self.rows else preset("neutral")

    def _take(
        self, step: int, phase: Phase, index: int, dialogue: Dialogue
    ) -> tuple[Take, Recording]:
        """The participant's clip of the dialogue."""
        user = self.user
        expressed = user.expressed(phase, index, dialogue)
        clip = self.recordings.clip(user, phase, index, dialogue, expressed)
        audio = None if clip.audio is None else str(clip.audio)
        take = Take(
            user.pid,
            phase,
            index,
            step,
            dialogue.text,
            dialogue.emotion,
            expressed,
            str(clip.video),
            audio,
            dialogue.duration_s,
        )
        return take, clip

    def _perceive(self, clip: Recording, chain: EmpathyChain) -> tuple[Encoding, Sight | None]:
        """The clip's encoding, and what the eye saw of it with eye sensing (raises
        MediaError, NoFaceError or OSError for a bad clip)."""
        cache = self.perception_cache
        if self.eyes is not None:
            if isinstance(cache, PerceptionCache):
                sight = cache.sight(clip.video, clip.audio, self.eyes)
            else:
                sight = self.eyes.perceive(clip.video, clip.audio)
            return sight.encoding, sight
        if cache is not None:
            return cache.encode(clip.video, clip.audio), None
        return chain.perceive(clip.video, clip.audio), None

    def _seen(self, take: Take, sight: Sight, head: NicoHead) -> Seen:
        """Turn NICO's head as the eye left it (so the face is rendered in that pose), keep
        the frame-by-frame record, and summarise it for the log."""
        final = sight.final
        head.set_neck(final.pan, final.tilt)
        path = Path(SIGHTS_DIR) / f"step-{take.step:04d}.npz"
        save_npz(self.folder / path, SIGHT_FORMAT, SIGHT_VERSION, sight.arrays())
        n = self.perception.face_config.frames_per_mean
        neck = sight.window_neck_deg(n)
        return Seen(
            len(sight.pan),
            sight.faces_found,
            tuple(neck["pan_deg"]),
            tuple(neck["tilt_deg"]),
            (round(float(np.degrees(final.pan)), 2), round(float(np.degrees(final.tilt)), 2)),
            str(path),
        )

    def _feel(self, enc: Encoding, m: _Models) -> AffectState:
        """The memory and mood after the clip (a condition that does not feel: the dialogue's
        perceived distribution as the mood)."""
        if self.behaviour.feels:
            return m.chain.feel(m.intrinsic, enc)
        counts = np.bincount(enc.probabilities.argmax(axis=1), minlength=len(EMOTIONS))
        perceived = (counts / counts.sum()).astype(np.float32)
        return AffectState(np.zeros(len(EMOTIONS), np.float32), perceived, 0)

    def _show(
        self, take: Take, code: np.ndarray, head: NicoHead, seconds: dict[str, float]
    ) -> Face:
        """Render NICO's face (and show it on the robot); its record."""
        t = time.perf_counter()
        head.set_expression(code)
        image = head.render("front", *self.face_size)
        seconds["render"] = time.perf_counter() - t
        where = f"{take.participant}, {take.phase} story, dialogue {take.index + 1}"
        robot = self.mirror.show(code, where)
        if robot is not None:
            seconds["robot_face"] = robot  # not part of the face's latency in the simulator
        face = face_path(take.step, take.phase, take.index)
        write_png(self.folder / face, image)
        return Face(tuple(code.tolist()), str(face))

    def _baseline(self, take: Take, mood: np.ndarray, m: _Models) -> Face | None:
        """The pre-trained actor's face for the same mood (evaluation story)."""
        if take.phase != "evaluation":
            return None
        base = m.baseline.act(mood)
        m.head.set_expression(base)
        path = face_path(take.step, take.phase, take.index, pretrained=True)
        write_png(self.folder / path, m.head.render("front", *self.face_size))
        return Face(tuple(base.tolist()), str(path))

    def _dialogue(
        self,
        step: int,
        phase: Phase,
        index: int,
        dialogue: Dialogue,
        m: _Models,
        journal: dict[str, Any],
    ) -> DialogueRecord | SkippedDialogue:
        """One dialogue through every stage: perceive, feel, choose and show the face, rate it
        (and the baseline's), learn from it."""
        take, clip = self._take(step, phase, index, dialogue)
        seconds: dict[str, float] = {}
        t = time.perf_counter()
        try:
            enc, sight = self._perceive(clip, m.chain)
        except (MediaError, NoFaceError, OSError) as exc:
            return self._skip(take, f"{clip.video.name}: {exc}")
        seconds["perception"] = time.perf_counter() - t
        seen = None if sight is None else self._seen(take, sight, m.head)
        t = time.perf_counter()
        state = self._feel(enc, m)
        seconds["affect"] = time.perf_counter() - t
        t = time.perf_counter()
        explore = self.behaviour.learns and phase == "training"
        x = FaceInput(state, enc, m.agent, explore, self.user.pid, self.user.seed, step)
        code = self.behaviour.face.face(x)
        seconds["actor"] = time.perf_counter() - t
        face = self._show(take, code, m.head, seconds)
        felt = Felt(tuple(state.memory.tolist()), tuple(state.mood.tolist()), state.valence)
        base = self._baseline(take, state.mood, m)
        t = time.perf_counter()
        ratings, baseline = rate(self, take, felt, face, base, journal)
        seconds["reward"] = time.perf_counter() - t
        t = time.perf_counter()
        if self.behaviour.learns and phase == "training" and ratings.reward is not None:
            learn(m.agent, m.buffer, self.learner, felt, face, ratings.reward, m.rehearsal)
        seconds["learn"] = time.perf_counter() - t
        perceived = Perceived(len(enc.features), tuple(enc.emotions))
        return DialogueRecord(take, perceived, felt, face, ratings, baseline, seconds, seen)

    def _skip(self, take: Take, reason: str) -> SkippedDialogue:
        """A dialogue whose clip could not be used: the last face and mood, no ratings."""
        last: DialogueRow | None = self.rows[-1] if self.rows else None
        zero = (0.0,) * len(EMOTIONS)
        felt = Felt(
            tuple(last["memory"]) if last else zero,
            tuple(last["mood"]) if last else zero,
            last["valence"] if last else 0,
        )
        code = self._face()
        face = Face(tuple(code.tolist()), last["face"] if last else "")
        return SkippedDialogue(take, reason, felt, face, self.oracle.judge("neutral", code)[2])

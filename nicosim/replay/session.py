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
import zlib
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
from affect.expression.replay_buffer import ReplayBuffer
from affect.intrinsic import AffectState, IntrinsicConfig, IntrinsicEmotions, PerceptionMemory
from affect.media import MediaError
from affect.perception.encoder import Perception
from affect.perception.faces import NoFaceError
from nicosim.render import write_png
from nicosim.replay.conditions import Condition, behaviour
from nicosim.replay.log import (
    FACES_DIR,
    LOG_JSONL,
    PHASES,
    DialogueRow,
    Phase,
    code_of,
    face_path,
    write_log,
)
from nicosim.replay.mirror import Mirror
from nicosim.replay.perception_cache import ClipEncoder
from nicosim.replay.raters import AnnotatorPanel
from nicosim.replay.rating import Learner, rate_and_learn
from nicosim.replay.state import ParticipantState
from nicosim.replay.story import Dialogue, Story
from nicosim.replay.users import Recordings, SyntheticUser

__all__ = ["Learner", "Session"]


@dataclass
class Session:
    """Everything one participant's replay needs (built in the process that runs it)."""

    user: SyntheticUser
    stories: tuple[Story, Story]
    perception: Perception
    perception_gwr: PerceptionMemory
    pretrained: Path
    recordings: Recordings
    participant: Any
    """A rater with ``rate(intended, code, **context) -> Rating`` (scripted or human)."""
    oracle: AppropriatenessOracle
    annotators: AnnotatorPanel
    learner: Learner
    folder: Path
    state: ParticipantState
    face_size: tuple[int, int] = (320, 240)
    on_dialogue: Callable[[DialogueRow], None] | None = None
    condition: Condition = "full"
    """What NICO runs with (:mod:`nicosim.replay.conditions`)."""
    perception_cache: ClipEncoder | None = None
    """Where clips already perceived (in another run of a study, or on a live participant's
    upload) are found, or None."""
    mirror: Mirror = field(default_factory=lambda: Mirror(None))
    """Shows each face on NICO's physical face too (see :mod:`nicosim.replay.mirror`)."""
    rows: list[DialogueRow] = field(default_factory=list)

    def plan(self) -> list[tuple[Phase, int, Dialogue]]:
        """(phase, index, dialogue) of every dialogue, in order."""
        pairs = zip(PHASES, self.stories, strict=True)
        return [(p, i, d) for p, story in pairs for i, d in enumerate(story.dialogues)]

    def run(self, resume: bool) -> list[DialogueRow]:
        """Tell both stories (continuing a saved state with ``resume``); return the log rows."""
        from nicosim.head import NicoHead

        if resume and self.state.exists():
            snap = self.state.load(self.perception_gwr)
            done, self.rows = snap.done, snap.rows
            intrinsic, agent, buffer = snap.intrinsic, snap.agent, snap.buffer
        else:
            done, self.rows = 0, []
            agent = DDPG.load(self.pretrained)
            seed = [self.user.seed, int(self.user.pid.lstrip("P") or 0)]
            config = IntrinsicConfig(modulation=behaviour(self.condition).modulation)
            intrinsic = EmpathyChain(self.perception, self.perception_gwr, agent, config).new_user(
                np.random.default_rng(seed)
            )
            buffer = ReplayBuffer(self.learner.buffer_size)
        chain = EmpathyChain(self.perception, self.perception_gwr, agent, intrinsic.config)
        baseline = DDPG.load(self.pretrained)
        journal = self.state.ratings()
        (self.folder / FACES_DIR).mkdir(parents=True, exist_ok=True)
        with NicoHead() as head:
            self._warm_up(head, intrinsic)
            for step, (phase, index, dialogue) in enumerate(self.plan()):
                if step < done:
                    continue
                row = self._dialogue(step, phase, index, dialogue, chain, intrinsic, baseline, head)
                if row["status"] == "ok":
                    learn = behaviour(self.condition).learns
                    rate_and_learn(self, row, agent, buffer, journal, learn=learn)
                self.rows.append(row)
                self.state.save(step + 1, self.rows, intrinsic, agent, buffer)
                write_log(self.folder / LOG_JSONL, self.rows)
                if self.on_dialogue is not None:
                    self.on_dialogue(row)
        return self.rows

    def _warm_up(self, head: Any, intrinsic: IntrinsicEmotions) -> None:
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

    def _dialogue(
        self,
        step: int,
        phase: Phase,
        index: int,
        dialogue: Dialogue,
        chain: EmpathyChain,
        intrinsic: IntrinsicEmotions,
        baseline: DDPG,
        head: Any,
    ) -> DialogueRow:
        user = self.user
        expressed = user.expressed(phase, index, dialogue)
        take = self.recordings.clip(user, phase, index, dialogue, expressed)
        clip = take.video
        row: DialogueRow = {
            "participant": user.pid,
            "phase": phase,
            "index": index,
            "step": step,
            "text": dialogue.text,
            "portrayed": dialogue.emotion,
            "expressed": expressed,
            "clip": str(clip),
            "audio": None if take.audio is None else str(take.audio),
            "duration_s": dialogue.duration_s,
            "status": "ok",
            "error": None,
        }
        seconds: dict[str, float] = {}
        t = time.perf_counter()
        try:
            if self.perception_cache is not None:
                enc = self.perception_cache.encode(clip, take.audio)
            else:
                enc = chain.perceive(clip, take.audio)
        except (MediaError, NoFaceError, OSError) as exc:
            return self._skip(row, f"{clip.name}: {exc}")
        seconds["perception"] = time.perf_counter() - t
        how = behaviour(self.condition)
        t = time.perf_counter()
        if how.face == "mimic":  # no memory or mood: the dialogue's perceived emotions
            counts = np.bincount(enc.probabilities.argmax(axis=1), minlength=len(EMOTIONS))
            perceived = (counts / counts.sum()).astype(np.float32)
            state = AffectState(np.zeros(len(EMOTIONS), np.float32), perceived, 0)
        else:
            state = chain.feel(intrinsic, enc)
        seconds["affect"] = time.perf_counter() - t
        t = time.perf_counter()
        if how.face == "mimic":
            code = preset(int(state.mood.argmax()))
        elif how.face == "random":  # keyed like the participant's draws: same in every run
            rng = np.random.default_rng([user.seed, zlib.crc32(user.pid.encode()), step])
            code = rng.uniform(-1.0, 1.0, 16).astype(np.float32)
        else:
            code = chain.express(state.mood, explore=how.learns and phase == "training")
        seconds["actor"] = time.perf_counter() - t
        t = time.perf_counter()
        head.set_expression(code)
        image = head.render("front", *self.face_size)
        seconds["render"] = time.perf_counter() - t
        robot = self.mirror.show(code, f"{user.pid}, {phase} story, dialogue {index + 1}")
        if robot is not None:
            seconds["robot_face"] = robot  # not part of the face's latency in the simulator
        face = face_path(step, phase, index)
        write_png(self.folder / face, image)
        row["windows"] = len(enc.features)
        row["perceived"] = enc.emotions
        row["memory"] = state.memory.tolist()
        row["mood"] = state.mood.tolist()
        row["valence"] = state.valence
        row["code"] = code.tolist()
        row["face"] = str(face)
        row["seconds"] = seconds
        row["face_latency_s"] = seconds["affect"] + seconds["actor"] + seconds["render"]
        if phase == "evaluation":  # the pre-trained actor's face for the same mood
            base = baseline.act(state.mood)
            head.set_expression(base)
            base_face = face_path(step, phase, index, pretrained=True)
            write_png(self.folder / base_face, head.render("front", *self.face_size))
            row["baseline"] = {"code": base.tolist(), "face": str(base_face)}
        return row

    def _skip(self, row: DialogueRow, reason: str) -> DialogueRow:
        """Mark ``row`` skipped: it keeps the last face and mood, and has no ratings."""
        last: DialogueRow | None = self.rows[-1] if self.rows else None
        zero = [0.0] * len(EMOTIONS)
        code = self._face()
        row["status"] = "skipped"
        row["error"] = reason
        row["windows"] = 0
        row["perceived"] = []
        row["memory"] = last["memory"] if last else zero
        row["mood"] = last["mood"] if last else zero
        row["valence"] = last["valence"] if last else 0
        row["code"] = code.tolist()
        row["shown"] = self.oracle.judge("neutral", code)[2]
        row["face"] = last["face"] if last else ""
        row["reward"] = None
        row["participant_rating"] = None
        row["annotator_ratings"] = None
        row["annotator_mean"] = None
        row["baseline"] = None
        row["seconds"] = {}
        row["face_latency_s"] = None
        return row

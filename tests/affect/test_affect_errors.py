"""affect's error classes sit under affect.errors and keep the built-in bases callers catch."""

from __future__ import annotations

import pytest

from affect.errors import InvalidInput, NicosimError
from affect.expression.rewards import RewardSourceError
from affect.io import SaveFileError
from affect.media import MediaError
from affect.perception.audio import AudioTooShortError
from affect.perception.face_crops import NoFaceError
from affect.perception.features import NoUsableDataError


@pytest.mark.parametrize(
    "cls", [SaveFileError, MediaError, AudioTooShortError, NoFaceError, NoUsableDataError]
)
def test_bad_input_errors_are_invalid_input_and_value_errors(cls: type[Exception]) -> None:
    assert issubclass(cls, InvalidInput)
    assert issubclass(cls, ValueError)
    assert issubclass(cls, NicosimError)


def test_a_failed_reward_source_stays_a_runtime_error() -> None:
    assert issubclass(RewardSourceError, NicosimError)
    assert issubclass(RewardSourceError, RuntimeError)

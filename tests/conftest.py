import warnings

import pytest


@pytest.fixture(autouse=True)
def _quiet_gymnasium_checker_warnings():
    # check_env warns that wrapped envs differ from env.unwrapped; wrapping is the point here.
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*different from the unwrapped version.*")
        yield

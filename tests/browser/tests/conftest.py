import pytest

from scentswarm_browser.harness import chromium


@pytest.fixture(scope="session")
def browser():
    with chromium() as b:
        yield b

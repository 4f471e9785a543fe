"""Test-wide settings: one torch thread per test process, and the PostgreSQL leg that CI cannot lose.

pytest-xdist runs two processes on two cores; more threads than cores make OpenMP spin and slow
everything down many times over.

`.ci/run` starts a PostgreSQL server and sets IBTS_REQUIRE_POSTGRES=1 beside IBTS_TEST_POSTGRES_URL: then a
PostgreSQL test that is skipped (`tests/server/conftest.py` fails it instead) or none that passes at all fails
the run, so a broken database setup can never turn into a green run on SQLite alone.
"""

import os

import pytest
import torch

torch.set_num_threads(1)

REQUIRE_POSTGRES = os.environ.get("IBTS_REQUIRE_POSTGRES") == "1"
"""Set by `.ci/run` when it started a PostgreSQL server: its tests must run and pass."""

_postgres = {"passed": 0, "skipped": 0}


def is_postgres_test(nodeid: str) -> bool:
    """Whether a test id is the PostgreSQL variant of a `database_url` test (`test_x[postgresql]`, `[postgresql-3]`)."""
    return "[" in nodeid and "postgresql" in nodeid.rsplit("[", 1)[1].rstrip("]").split("-")


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    if not is_postgres_test(report.nodeid):
        return
    if report.skipped:
        _postgres["skipped"] += 1
    elif report.when == "call" and report.passed:
        _postgres["passed"] += 1


def pytest_sessionfinish(session: pytest.Session) -> None:
    if not REQUIRE_POSTGRES or hasattr(session.config, "workerinput"):  # xdist workers report to the controller
        return
    if _postgres["skipped"] or not _postgres["passed"]:
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


def pytest_terminal_summary(terminalreporter, exitstatus: int, config: pytest.Config) -> None:
    if REQUIRE_POSTGRES and (_postgres["skipped"] or not _postgres["passed"]):
        terminalreporter.write_line(
            f"IBTS_REQUIRE_POSTGRES=1 but {_postgres['passed']} PostgreSQL tests passed and {_postgres['skipped']} "
            "were skipped: the PostgreSQL leg did not run (is IBTS_TEST_POSTGRES_URL set and the server up?)",
            red=True)


@pytest.fixture(autouse=True)
def _no_agent_spec_policy_leaks_between_tests():
    """A server built by a test restricts the process's agent specs (`agents.specs.restrict`); lift it after."""
    from agents.specs import restrict

    yield
    restrict(None)


@pytest.fixture(autouse=True, scope="session")
def _browser_tests_bypass_the_pages_csp():
    """Browser contexts of the tests bypass the pages' Content-Security-Policy by default.

    Playwright evaluates the tests' own `wait_for_function` strings in the page, which the server's policy
    (`script-src 'self'`, no eval) rightly refuses. `tests/study/test_browser_csp.py` opens the pages under
    the policy itself (`bypass_csp=False`) and checks that nothing of theirs is refused.
    """
    try:
        from playwright.sync_api import Browser
    except ImportError:
        yield
        return
    original = Browser.new_context

    def new_context(self, *args, **kwargs):
        kwargs.setdefault("bypass_csp", True)
        return original(self, *args, **kwargs)

    Browser.new_context = new_context
    yield
    Browser.new_context = original

# carruthers_ros: the two commands of the README, and the setup they share.
.PHONY: setup run test test-fast test-unit test-integration test-system lint clean

setup:
	@bash scripts/setup.sh

# The main job on the embedded default scenario.
run: setup
	@bash scripts/with_env.sh python -m carruthers_ros.tools.readiness_demo

# Two workers (pytest-xdist), each group of tests on one (conftest.py groups them by module,
# the Ray modules share one, and orders the groups dearest first, the order xdist keeps with
# --no-loadscope-reorder): a node set waits on DDS while the other worker computes.
PYTEST_N ?= -n 2 --dist loadgroup --no-loadscope-reorder

test: setup
	@bash scripts/with_env.sh python -m pytest -q $(PYTEST_N) test

# The fast loop while working: everything but the tests marked slow (node sets, training,
# rollouts, full-horizon planning).
test-fast: setup
	@bash scripts/with_env.sh python -m pytest -q $(PYTEST_N) -m "not slow" test

# One group at a time (setup.cfg declares them; every test is in exactly one).
test-unit: setup
	@bash scripts/with_env.sh python -m pytest -q $(PYTEST_N) -m unit test

test-integration: setup
	@bash scripts/with_env.sh python -m pytest -q $(PYTEST_N) -m integration test

test-system: setup
	@bash scripts/with_env.sh python -m pytest -q $(PYTEST_N) -m system test

clean:
	rm -rf .venv build setup_env.sh

# flake8 and pydocstyle with setup.cfg's options (test/test_lint.py runs the same in the suite).
lint: setup
	@bash scripts/with_env.sh python -m flake8 carruthers_ros bench scripts test launch setup.py
	@bash scripts/with_env.sh python -m pydocstyle --config=setup.cfg carruthers_ros bench scripts test launch setup.py

# carruthers_ros: the two commands of the README, and the setup they share.
.PHONY: setup run test clean

setup:
	@bash scripts/setup.sh

# The main job on the embedded default scenario.
run: setup
	@bash scripts/with_env.sh python -m carruthers_ros.tools.readiness_demo

test: setup
	@bash scripts/with_env.sh python -m pytest -q test

clean:
	rm -rf .venv build setup_env.sh

# The two commands of the README. Both set everything up on a fresh machine (scripts/setup.sh).
SHELL := /bin/bash
export MUJOCO_GL ?= egl
DEMO := shopvrb2-data/demo

.PHONY: demo test setup bench

setup:
	@scripts/setup.sh

demo: setup
	rm -rf $(DEMO) $(DEMO)-scene_*.png
	.venv/bin/shopvrb2 generate --scenes 24 --workers 2 --shard-size 8 --out $(DEMO)
	.venv/bin/shopvrb2 info $(DEMO)
	.venv/bin/shopvrb2 show $(DEMO) --scene 0 --out $(DEMO)-scene_0.png
	.venv/bin/shopvrb2 show $(DEMO) --scene 8 --out $(DEMO)-scene_8.png
	rm -rf $(DEMO)-results && mkdir -p $(DEMO)-results
	.venv/bin/shopvrb2 keygen --out $(DEMO)-results/organiser
	.venv/bin/shopvrb2 evaluate oracle --data $(DEMO) --split test --workers 2 --sign-key $(DEMO)-results/organiser.key --out $(DEMO)-results/oracle
	.venv/bin/shopvrb2 evaluate random --data $(DEMO) --split test --workers 2 --sign-key $(DEMO)-results/organiser.key --out $(DEMO)-results/random
	.venv/bin/shopvrb2 verify $(DEMO)-results/oracle --data $(DEMO) --workers 2 --sign-key $(DEMO)-results/organiser.key
	.venv/bin/shopvrb2 verify $(DEMO)-results/random --data $(DEMO) --workers 2 --sign-key $(DEMO)-results/organiser.key
	.venv/bin/shopvrb2 leaderboard $(DEMO)-results/oracle $(DEMO)-results/random --out $(DEMO)-results/site \
		--public-key $(DEMO)-results/organiser.pub --fingerprint $$(sha256sum $(DEMO)/manifest.json | cut -d' ' -f1)

test: setup
	.venv/bin/python -m pytest -q -n 2

bench: setup
	.venv/bin/python bench/scene_throughput.py

# Two commands do all set-up on a fresh machine (see README):
#   make demo   creates .venv, installs sracomp, runs the comparison on built-in defaults
#   make test   creates .venv if needed, installs the test extras and the system packages the
#               tests need (as root, with apt), runs ruff and the whole test suite — including
#               the ROS 1 integration tests in .venv-ros, a venv over Debian's /usr/bin/python3
#               that sees Debian's rospy
PYTHON    ?= python3
VENV      := .venv
BIN       := $(VENV)/bin
ROSVENV   := .venv-ros
ROSBIN    := $(ROSVENV)/bin
SYSPYTHON := /usr/bin/python3

# Headless OpenGL for MuJoCo's offscreen rendering (Mesa EGL), and ROS 1 from Debian.
SYSDEPS := libegl1 libegl-mesa0 libgl1-mesa-dri \
           ros-core python3-rospy python3-tf2-ros python3-tf2-msgs python3-geometry-msgs \
           python3-sensor-msgs python3-std-msgs python3-diagnostic-msgs python3-genpy

.PHONY: demo test lint sysdeps clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(VENV)/.installed-test: pyproject.toml $(VENV)/.installed
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@

demo: $(VENV)/.installed
	$(BIN)/sracomp compare --presets ud,lr,fb,random3d --methods none,nbm,rjm_fd,rjm,ours,oracle_rts,oracle \
		--conditions paper,datasheet --out runs/demo

# Installs what is missing with apt when running as root (CI); otherwise says what the tests
# that need it will skip.
sysdeps:
	@missing=""; for p in $(SYSDEPS); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -z "$$missing" ]; then exit 0; fi; \
	if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	  echo "installing system packages:$$missing"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing >/dev/null; \
	else \
	  echo "note: system packages missing:$$missing (not root: the tests that need them skip)"; \
	fi

$(ROSVENV)/.installed: pyproject.toml
	@if [ -x $(SYSPYTHON) ] && $(SYSPYTHON) -c "import rospy" 2>/dev/null; then \
	  $(SYSPYTHON) -m venv --system-site-packages $(ROSVENV) && \
	  $(ROSBIN)/python -m pip install --quiet -e '.[test]' && touch $@; \
	else echo "note: Debian's rospy is not installed: the ROS 1 integration tests skip"; fi

lint: $(VENV)/.installed-test
	$(BIN)/ruff check src tests benchmarks

test: lint sysdeps
	$(MAKE) --no-print-directory $(ROSVENV)/.installed
	$(BIN)/python -m pytest -m "not ros"
	@if [ -f $(ROSVENV)/.installed ]; then $(ROSBIN)/python -m pytest -m ros tests/test_ros_live.py; fi

clean:
	rm -rf $(VENV) $(ROSVENV) runs build src/*.egg-info .pytest_cache

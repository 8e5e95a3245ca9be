# The station's entry points. `make demo` and `make test` run the setup first when needed.
#   make setup   install Debian's ROS 1 packages, make the venv, build the workspace
#   make demo    the calibrated station picking headless in auto mode on a scenario (SCENARIO=file.yaml;
#                default scenarios/default.yaml); writes a report to reports/demo/<scenario>/
#   make test    every test: lint, pytest on the ROS-free cores, the rostest suite, and the station
#                placing bottles from a catkin install space (INSTALL_DIR, default catkin_ws/install_test)
#   make install the workspace installed into INSTALL_DIR (scripts/setup --install)
#   make bench   BENCH=sim (or motion, detection, ...): a benchmark, prints JSON
SHELL := /bin/bash
ROOT := $(abspath $(dir $(lastword $(MAKEFILE_LIST))))
STAMP := $(ROOT)/catkin_ws/devel/.station_setup_stamp
SETUP_INPUTS := $(ROOT)/scripts/setup $(ROOT)/scripts/apt-packages.txt $(ROOT)/scripts/apt-packages-dev.txt \
	$(wildcard $(ROOT)/requirements/*.txt) \
	$(shell find $(ROOT)/catkin_ws/src -name package.xml -o -name CMakeLists.txt -o -name setup.py \
	  -o -name '*.msg' -o -name '*.srv' -o -name '*.action' 2>/dev/null | grep -v '^$(ROOT)/catkin_ws/src/CMakeLists.txt$$')
ENV := source $(ROOT)/scripts/env.sh &&
BENCH ?= sim
INSTALL_DIR ?= $(ROOT)/catkin_ws/install_test

.PHONY: setup demo test unit rostest install bench lint clean
setup:
	$(ROOT)/scripts/setup
	@touch $(STAMP)

$(STAMP): $(SETUP_INPUTS)
	$(ROOT)/scripts/setup
	@touch $(STAMP)

demo: $(STAMP)
	$(ENV) python $(ROOT)/scripts/demo $(if $(SCENARIO),--scenario $(SCENARIO)) $(DEMO_ARGS)

test: $(STAMP)
	$(ENV) $(ROOT)/scripts/lint
	$(ENV) $(ROOT)/scripts/run_tests

install: $(STAMP)
	$(ROOT)/scripts/setup --no-apt --install $(INSTALL_DIR)

unit: $(STAMP)
	$(ENV) $(ROOT)/scripts/run_tests --unit

rostest: $(STAMP)
	$(ENV) $(ROOT)/scripts/run_tests --rostest

bench: $(STAMP)
	$(ENV) python $(ROOT)/scripts/bench $(BENCH) $(BENCH_ARGS)

lint: $(STAMP)
	$(ENV) $(ROOT)/scripts/lint

clean:
	rm -rf $(ROOT)/catkin_ws/build $(ROOT)/catkin_ws/devel $(ROOT)/catkin_ws/build_install $(ROOT)/catkin_ws/install_test

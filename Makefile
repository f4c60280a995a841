# aerotether build. Objects under build/, the binary at build/aerotether.
#   make            build the aerotether binary (installs missing Debian packages as root)
#   make test       build and run the whole test suite
#   make bench      build and run the benchmarks (optimised build)
#   make serve      build and start the service on http://localhost:8080
#   make asan       the whole suite under ASan/UBSan (= make SANITIZER=address,undefined test)
#   make tsan       the server tests under ThreadSanitizer (tests/tsan.supp: uninstrumented libs)
#   make chaos      the service under attack and faults (tests/chaos/chaos.sh, a few minutes)
#   make chaos-pg   3 replicas on one PostgreSQL under kill -9 (heavier than in make test)
#   make bench-pg   PostgreSQL vs SQLite store benchmarks (claims, latency, status p99, grid)
#   make clean

CC       ?= cc
BUILD    ?= build
SANITIZER ?=
PORT     ?= 8080

# Debian packages the build and the tests need (pkg-config name:Debian package).
PKGS     := libcjson:libcjson-dev cmocka:libcmocka-dev libmicrohttpd:libmicrohttpd-dev \
            sqlite3:libsqlite3-dev libcurl:libcurl4-openssl-dev osmesa:libosmesa6-dev \
            libpng:libpng-dev freetype2:libfreetype-dev lapacke:liblapacke-dev \
            nettle:nettle-dev zlib:zlib1g-dev libpq:libpq-dev
# Files that must exist (path:Debian package). PostgreSQL's server: the tests start one
# (tests/pgtest.c); python3-yaml: the deploy lint (tools/lint_deploy.py); node and npm: the
# OpenAPI checks (tests/test_openapi.c).
FILES    := /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf:fonts-dejavu-core \
            /usr/lib/postgresql/15/bin/initdb:postgresql \
            /usr/lib/python3/dist-packages/yaml/__init__.py:python3-yaml \
            /usr/bin/node:nodejs /usr/bin/npm:npm
PKG_NAMES := $(foreach p,$(PKGS),$(word 1,$(subst :, ,$(p))))

WARN     := -Wall -Wextra -Werror -Wshadow -Wstrict-prototypes -Wmissing-prototypes \
            -Wpointer-arith -Wcast-qual -Wwrite-strings -Wvla -Wformat=2 -Wundef
OPT      ?= -O2
CFLAGS_BASE := -std=c11 -D_POSIX_C_SOURCE=200809L $(OPT) -g $(WARN) -I. -fno-math-errno -MMD -MP
comma    := ,
ifneq ($(SANITIZER),)
  # one build directory per sanitizer set: objects of different sets never mix
  BUILD  := build/san-$(subst $(comma),-,$(SANITIZER))
  CFLAGS_BASE += -fsanitize=$(SANITIZER) -fno-omit-frame-pointer -fno-sanitize-recover=all
  LDFLAGS += -fsanitize=$(SANITIZER)
endif
ifneq ($(findstring thread,$(SANITIZER)),)
  # gcc instruments the ifunc resolvers of target_clones, which run before the TSan runtime
  # is up (a segfault at load): the TSan build takes the scalar element loop, and any
  # target_clones attribute becomes a harmless one
  CFLAGS_BASE += -DSIM_NO_AVX2 '-Dtarget_clones(...)=unused'
endif

# pkg-config is only asked once the dependency check has passed.
PKG_CFLAGS = $(shell pkg-config --cflags $(PKG_NAMES) 2>/dev/null)
# libOSMesa is not linked: render/gl_osmesa.c dlopens it at the first render context, so
# the commands that never render do not load the GL stack (its headers are still needed).
PKG_LIBS   = $(shell pkg-config --libs libcjson libmicrohttpd sqlite3 libpng freetype2 lapacke nettle zlib libpq 2>/dev/null) -ldl
CURL_LIBS  = $(shell pkg-config --libs libcurl 2>/dev/null)
CMOCKA_LIBS = $(shell pkg-config --libs cmocka 2>/dev/null) $(CURL_LIBS)

CFLAGS   := $(CFLAGS_BASE)
LDLIBS   := -lm -lpthread

SIM_SRC    := $(wildcard sim/*.c)
API_SRC    := $(wildcard api/*.c)
SERVER_SRC := $(filter-out server/main.c,$(wildcard server/*.c))
RENDER_SRC := $(wildcard render/*.c)
LIB_SRC    := $(SIM_SRC) $(API_SRC) $(SERVER_SRC) $(RENDER_SRC)
LIB_OBJ    := $(LIB_SRC:%.c=$(BUILD)/%.o)
TEST_SRC   := $(wildcard tests/test_*.c)
TEST_BIN   := $(TEST_SRC:tests/%.c=$(BUILD)/tests/%)
BIN        := $(BUILD)/aerotether

.PHONY: npm-tools
.PHONY: all test asan tsan tsan-run chaos chaos-pg bench-pg bench bench-instr bench-turb bench-sixdof serve clean deps format check-format validate
all: deps
	@$(MAKE) --no-print-directory $(BIN)

# Check the Debian packages with pkg-config; install the missing ones when root on Debian.
deps:
	@sh tools/deps.sh $(PKGS) $(FILES)

# sim/ is the hot path: -O3 (vectorised loops; no -ffast-math and no FMA contraction under
# -std=c11, so the numbers are those of -O2). SIM_OPT=-O2 to compare.
SIM_OPT  ?= -O3
$(BUILD)/sim/%.o: CFLAGS += $(SIM_OPT)

$(BUILD)/%.o: %.c
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) $(PKG_CFLAGS) -c $< -o $@

# The version (api/provenance.h): `git describe` of the tree, "unknown" without git, or
# make VERSION=... (deploy/Dockerfile passes its build argument). build/version.h is
# rewritten only when it changes, so a new commit rebuilds one object.
ifeq ($(origin VERSION),undefined)
  VERSION := $(shell git describe --always --dirty 2>/dev/null || echo unknown)
endif
.PHONY: FORCE
$(BUILD)/version.h: FORCE
	@mkdir -p $(BUILD)
	@printf '#define AEROTETHER_VERSION "%s"\n' '$(VERSION)' > $@.tmp
	@cmp -s $@.tmp $@ && rm -f $@.tmp || mv $@.tmp $@
$(BUILD)/api/provenance.o: $(BUILD)/version.h
$(BUILD)/api/provenance.o: CFLAGS += -I$(BUILD)

$(BUILD)/libaerotether.a: $(LIB_OBJ)
	@rm -f $@
	ar rcs $@ $^

$(BIN): $(BUILD)/server/main.o $(BUILD)/libaerotether.a
	$(CC) $(LDFLAGS) -o $@ $^ $(PKG_LIBS) $(LDLIBS)

$(BUILD)/tests/%: $(BUILD)/tests/%.o $(BUILD)/tests/support.o $(BUILD)/tests/models.o \
                  $(BUILD)/tests/http_client.o $(BUILD)/tests/pgtest.o $(BUILD)/libaerotether.a
	$(CC) $(LDFLAGS) -o $@ $^ $(CMOCKA_LIBS) $(PKG_LIBS) $(LDLIBS)

test: deps npm-tools
	@$(MAKE) --no-print-directory $(TEST_BIN) $(BIN)
	@sh tests/run.sh $(BUILD) $(TEST_BIN)

# The OpenAPI checks' tools (tests/test_openapi.c): npm packages pinned by tests/package.json
# and tests/package-lock.json, installed into tests/node_modules by npm ci when the lock file
# is newer. Under CI a failed install fails the build; elsewhere the test says it skipped.
NPM_STAMP := tests/node_modules/.package-lock.json
npm-tools:
	@if [ ! -f $(NPM_STAMP) ] || [ tests/package-lock.json -nt $(NPM_STAMP) ]; then \
	  echo "npm ci (tests/package-lock.json)"; \
	  (cd tests && npm ci --no-audit --no-fund --loglevel=error) || [ -z "$$CI" ]; \
	fi

# AEROTETHER_TEST_SLOW: the browser tests' wait ceilings x5 (sanitizer builds run slower)
asan:
	@AEROTETHER_TEST_SLOW=5 $(MAKE) --no-print-directory SANITIZER=address,undefined test

# The tests that run the service's threads (HTTP, event streams, workers, store, renders).
SERVER_TESTS := test_http test_http_hardening test_jobs test_pool test_server_analysis \
                test_render_http test_store test_metrics test_traj
tsan: deps
	@$(MAKE) --no-print-directory SANITIZER=thread tsan-run

tsan-run:
	@$(MAKE) --no-print-directory $(SERVER_TESTS:%=$(BUILD)/tests/%) $(BIN)
	@AEROTETHER_TEST_SLOW=5 \
	  TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 suppressions=$(CURDIR)/tests/tsan.supp" \
	  sh tests/run.sh $(BUILD) $(SERVER_TESTS:%=$(BUILD)/tests/%)

chaos: all
	sh tests/chaos/chaos.sh $(BIN)

# The multi-replica chaos test, heavier than in `make test`: 3 replicas on one PostgreSQL,
# 120 runs, 40 kill -9 (tests/test_pg_replicas.c).
chaos-pg: deps
	@$(MAKE) --no-print-directory $(BUILD)/tests/test_pg_replicas $(BIN)
	PG_CHAOS_RUNS=120 PG_CHAOS_KILLS=40 sh tests/run.sh $(BUILD) $(BUILD)/tests/test_pg_replicas

# PostgreSQL vs SQLite: claims, submission -> first progress, status p99, a grid on 1 vs 2
# replicas (tests/bench/bench_pg.c; starts its own PostgreSQL).
bench-pg: deps
	@$(MAKE) --no-print-directory $(BUILD)/bench_pg $(BIN)
	AEROTETHER_BIN=$(BIN) $(BUILD)/bench_pg

# The validation record (issue 16): every reproduction case, docs/validation.md and its plots.
# The plots need Debian's matplotlib (installed here, not for `make test`, which runs the
# fast subset --quick through tests/test_validate.c).
VALIDATE_FILES := /usr/lib/python3/dist-packages/matplotlib/__init__.py:python3-matplotlib
validate: deps
	@sh tools/deps.sh $(VALIDATE_FILES)
	@$(MAKE) --no-print-directory $(BIN)
	/usr/bin/python3 tools/validate.py --bin $(BIN)

# tools/coef_example.c: a scenario's body.coefficients resampled from the hull + fin estimate
$(BUILD)/coef_example: $(BUILD)/tools/coef_example.o $(BUILD)/tests/models.o $(BUILD)/libaerotether.a
	$(CC) $(LDFLAGS) -o $@ $^ $(PKG_LIBS) $(LDLIBS)

$(BUILD)/bench: $(BUILD)/tests/bench/bench.o $(BUILD)/tests/models.o $(BUILD)/libaerotether.a
	$(CC) $(LDFLAGS) -o $@ $^ $(PKG_LIBS) $(LDLIBS)

$(BUILD)/bench_physics: $(BUILD)/tests/bench/bench_physics.o $(BUILD)/tests/models.o \
                        $(BUILD)/tests/support.o $(BUILD)/libaerotether.a
	$(CC) $(LDFLAGS) -o $@ $^ $(CMOCKA_LIBS) $(PKG_LIBS) $(LDLIBS)

$(BUILD)/bench_pg: $(BUILD)/tests/bench/bench_pg.o $(BUILD)/tests/pgtest.o \
                   $(BUILD)/tests/http_client.o $(BUILD)/tests/support.o $(BUILD)/tests/models.o \
                   $(BUILD)/libaerotether.a
	$(CC) $(LDFLAGS) -o $@ $^ $(CMOCKA_LIBS) $(PKG_LIBS) $(LDLIBS)

$(BUILD)/bench_render: $(BUILD)/tests/bench/bench_render.o $(BUILD)/tests/models.o $(BUILD)/libaerotether.a
	$(CC) $(LDFLAGS) -o $@ $^ $(PKG_LIBS) $(LDLIBS)

$(BUILD)/bench_wind: $(BUILD)/tests/bench/bench_wind.o $(BUILD)/tests/models.o $(BUILD)/libaerotether.a
	$(CC) $(LDFLAGS) -o $@ $^ $(PKG_LIBS) $(LDLIBS)

$(BUILD)/bench_instr: $(BUILD)/tests/bench/bench_instr.o $(BUILD)/tests/models.o $(BUILD)/libaerotether.a
	$(CC) $(LDFLAGS) -o $@ $^ $(PKG_LIBS) $(LDLIBS)

$(BUILD)/bench_speed: $(BUILD)/tests/bench/bench_speed.o $(BUILD)/tests/models.o \
                      $(BUILD)/tests/support.o $(BUILD)/libaerotether.a
	$(CC) $(LDFLAGS) -o $@ $^ $(CMOCKA_LIBS) $(PKG_LIBS) $(LDLIBS)

$(BUILD)/bench_turb: $(BUILD)/tests/bench/bench_turb.o $(BUILD)/tests/support.o $(BUILD)/libaerotether.a
	$(CC) $(LDFLAGS) -o $@ $^ $(CMOCKA_LIBS) $(PKG_LIBS) $(LDLIBS)

$(BUILD)/bench_batch: $(BUILD)/tests/bench/bench_batch.o $(BUILD)/tests/http_client.o $(BUILD)/tests/support.o $(BUILD)/libaerotether.a
	$(CC) $(LDFLAGS) -o $@ $^ $(CMOCKA_LIBS) $(PKG_LIBS) $(LDLIBS)

$(BUILD)/bench_traj: $(BUILD)/tests/bench/bench_traj.o $(BUILD)/tests/http_client.o $(BUILD)/tests/support.o $(BUILD)/libaerotether.a
	$(CC) $(LDFLAGS) -o $@ $^ $(CMOCKA_LIBS) $(PKG_LIBS) $(LDLIBS)

# callgrind instructions per simulated second of the LAR turbulent example, with and without
# the turbulence, RK4 1 ms and auto, ros2 10 and 20 ms, and the derivative calls alone at 10
# and 20 ms (load-independent; needs valgrind); then the wall and CPU time of whole 600 s runs
# at the same steps, with and without, 5 interleaved rounds (the load printed)
bench-turb: deps
	@sh tools/deps.sh /usr/bin/valgrind:valgrind
	@$(MAKE) --no-print-directory $(BUILD)/bench_turb
	sh tools/bench_turb.sh $(BUILD)/bench_turb 0.001 auto 0.01:ros2 0.02:ros2
	$(BUILD)/bench_turb wall 5 600 0.001 auto 0.01:ros2 0.02:ros2

# callgrind instructions per node-step of the line kernel (load-independent; needs valgrind)
# The 6-DOF body's cost in callgrind instructions (tools/bench_sixdof.sh; needs valgrind).
bench-sixdof: deps
	@sh tools/deps.sh /usr/bin/valgrind:valgrind
	@$(MAKE) --no-print-directory $(BUILD)/bench
	sh tools/bench_sixdof.sh $(BUILD)/bench

bench-instr: deps
	@sh tools/deps.sh /usr/bin/valgrind:valgrind
	@$(MAKE) --no-print-directory $(BUILD)/bench_instr
	sh tools/bench_instr.sh $(BUILD)/bench_instr 10 30 100

bench: deps
	@$(MAKE) --no-print-directory $(BUILD)/bench $(BUILD)/bench_wind $(BUILD)/bench_render $(BUILD)/bench_speed $(BUILD)/bench_batch $(BUILD)/bench_physics $(BIN)
	$(BUILD)/bench
	$(BUILD)/bench_speed
	$(BUILD)/bench_physics
	$(BUILD)/bench_wind
	$(BUILD)/bench_render
	$(BUILD)/bench_batch
	@$(MAKE) --no-print-directory $(BUILD)/bench_traj
	$(BUILD)/bench_traj
	@command -v wrk >/dev/null 2>&1 || { [ "$$(id -u)" = 0 ] && apt-get install -y -qq wrk >/dev/null; } || true
	sh tests/bench/bench_http.sh $(BIN)

serve: all
	$(BIN) serve --port $(PORT) --data ./data

format:
	clang-format -i sim/*.[ch] api/*.[ch] server/*.[ch] render/*.[ch] tests/*.[ch] tests/bench/*.c

check-format:
	clang-format --dry-run --Werror sim/*.[ch] api/*.[ch] server/*.[ch] render/*.[ch] tests/*.[ch] tests/bench/*.c

clean:
	rm -rf build

-include $(shell find $(BUILD) -name '*.d' 2>/dev/null)

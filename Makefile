# SPDX-License-Identifier: GPL-2.0-or-later
# gustcue build. Honours CC, CFLAGS, CPPFLAGS, LDFLAGS (appended to, never replaced), DESTDIR, PREFIX,
# SYSCONFDIR, LIBDIR, DATADIR, MANDIR, XPLANEDIR, PKGCONFIGDIR, CACHEDIR, PYTHON_TOOLS and -j. Targets: all
# xplane check check-asan bench demo omct install uninstall install-xplane clean deps deb mutants man fuzz.

CC         ?= cc
CFLAGS     ?= -O2 -g
PREFIX     ?= /usr/local
SYSCONFDIR ?= $(PREFIX)/etc
LIBDIR     ?= $(PREFIX)/lib
BINDIR     ?= $(PREFIX)/bin
INCLUDEDIR ?= $(PREFIX)/include
DATADIR    ?= $(PREFIX)/share
MANDIR     ?= $(DATADIR)/man
# The Python tools (tools/gustcue_tools) as a private package of the programs, as Debian keeps an
# application's own modules (/usr/share/PACKAGE): no pip, no Python-version directory, nothing on other
# programs' import path; the launchers in BINDIR run INSTALL_PYTHON (Debian's, with python3-can,
# python3-numpy, python3-scipy, python3-matplotlib from apt) and put PYTOOLSDIR first on its path.
PYTOOLSDIR ?= $(DATADIR)/gustcue/python
# The X-Plane plugin's folder (lin_x64/gustcue.xpl), linked into an X-Plane installation by
# gustcue-xplane-link; the pkg-config file; the turbulence cache the installed plugin.conf names (empty: none,
# the conf's default; the Debian package sets /var/cache/gustcue).
XPLANEDIR  ?= $(PREFIX)/lib/gustcue/xplane
PKGCONFIGDIR ?= $(LIBDIR)/pkgconfig
CACHEDIR   ?=
INSTALL_PYTHON ?= /usr/bin/python3
PY_TOOLS   := gustcue-canlog gustcue-drives gustcue-canopen-check gustcue-fit gustcue-jsbsim gustcue-report
MAN_PAGES  := $(sort $(wildcard man/*.1))
INSTALL    ?= install
PKG_CONFIG ?= pkg-config
PYTHON     ?= python3

# BUILD is the output tree; SAN=1 builds everything with AddressSanitizer and UBSan (check-asan).
BUILD ?= build
SAN   ?= 0

# The version: the file VERSION, its one line that is not a comment (tools/set-version changes it).
VERSION := $(shell sed -n '/^[^\#]/p' VERSION)
ifeq ($(VERSION),)
$(error VERSION: no version line (the file holds one line that is not a comment, e.g. 0.1.0))
endif

GC_WARN     := -std=c11 -Wall -Wextra -Werror -Wshadow -Wstrict-prototypes -Wmissing-prototypes
GC_CPPFLAGS := -Iinclude -Isrc -D_POSIX_C_SOURCE=200809L -D_DEFAULT_SOURCE -DGC_VERSION=\"$(VERSION)\" \
               -DGC_SYSCONFDIR=\"$(SYSCONFDIR)\"
# -falign-functions=64: every function starts on a cache line, so the real-time path's cost does not move
# with where the linker happens to place code (the restructuring into block folders moved the bare CAN
# cycle by 7 % at the same instruction count; bench/compare.sh measures it).
GC_CFLAGS   := $(GC_WARN) -fPIC -fvisibility=hidden -falign-functions=64
ifeq ($(SAN),1)
GC_CFLAGS   += -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
GC_LDFLAGS  := -fsanitize=address,undefined
endif

INIH_CFLAGS   := $(shell $(PKG_CONFIG) --cflags inih 2>/dev/null)
INIH_LIBS     := $(shell $(PKG_CONFIG) --libs inih 2>/dev/null || echo -linih)
FFTW_CFLAGS   := $(shell $(PKG_CONFIG) --cflags fftw3f 2>/dev/null)
FFTW_LIBS     := -lfftw3f_threads $(shell $(PKG_CONFIG) --libs fftw3f 2>/dev/null || echo -lfftw3f)
CMOCKA_CFLAGS := $(shell $(PKG_CONFIG) --cflags cmocka 2>/dev/null)
CMOCKA_LIBS   := $(shell $(PKG_CONFIG) --libs cmocka 2>/dev/null || echo -lcmocka)
ODE_CFLAGS    := $(shell $(PKG_CONFIG) --cflags ode 2>/dev/null)
ODE_LIBS      := $(shell $(PKG_CONFIG) --libs ode 2>/dev/null || echo -lode)

# The library's blocks, one folder each (README, Layout); the plugin links them all, the host only block 1's.
BLOCKS    := util motion turb flight drives core
LIB_SRC   := $(sort $(foreach b,$(BLOCKS),$(wildcard src/$(b)/*.c))) src/gustcue.c
LIB_OBJ   := $(LIB_SRC:src/%.c=$(BUILD)/obj/%.o)
# The host (and the fake X-Plane of tests/xplane/) link block 1, the flight model, and util statically.
HOST_LIB_OBJ := $(filter $(BUILD)/obj/flight/% $(BUILD)/obj/util/%,$(LIB_OBJ))
SUNDIALS_LIBS := -lsundials_cvode -lsundials_sunlinsoldense -lsundials_sunmatrixdense -lsundials_nvecserial
LIB_LIBS  := $(INIH_LIBS) $(FFTW_LIBS) $(SUNDIALS_LIBS) -lm -pthread
# The test platform (src/platform/, README): the ODE motion base and its CiA 402 drives. Not part of the
# plugin; its modules (gc_*.c) link into the platform's programs (main-*.c) and the unit tests.
PLAT_SRC  := $(sort $(wildcard src/platform/gc_*.c))
PLAT_OBJ  := $(PLAT_SRC:src/%.c=$(BUILD)/obj/%.o)
PLAT_LIBS := $(ODE_LIBS) $(INIH_LIBS) -lm -pthread
HOST_SRC  := $(sort $(wildcard host/*.c))
TEST_SRC  := $(sort $(wildcard tests/unit/test_*.c))
TEST_BIN  := $(TEST_SRC:tests/unit/%.c=$(BUILD)/tests/%)
BENCH_SRC := $(sort $(wildcard bench/bench_*.c))
BENCH_BIN := $(BENCH_SRC:bench/%.c=$(BUILD)/bench/%)

# The X-Plane adapter (src/xplane/, README "X-Plane"): gustcue.xpl in X-Plane's plugin layout, the library
# objects linked in statically. XPLM_SDK=/path/to/SDK builds against the SDK's CHeaders/XPLM instead of our
# declarations (src/xplane/gc_xplm.h).
XPL_SRC := $(sort $(wildcard src/xplane/*.c))
XPL_OBJ := $(XPL_SRC:src/%.c=$(BUILD)/obj/%.o)
XPL     := $(BUILD)/xplane/gustcue/lin_x64/gustcue.xpl
XPLM_SDK ?=
ifneq ($(XPLM_SDK),)
$(XPL_OBJ): GC_CPPFLAGS += -DGC_XPLM_SDK -DLIN=1 -DXPLM200=1 -DXPLM210=1 -I$(XPLM_SDK)/CHeaders/XPLM
endif

PLUGIN := $(BUILD)/gustcue.so
HOST_BIN := $(BUILD)/gustcue-host
OMCT   := $(BUILD)/gustcue-omct
PLATFORM := $(BUILD)/gustcue-platform

.PHONY: all xplane install-xplane install-files deb check check-asan bench bench-compare demo omct install uninstall clean deps check-vcan-smoke check-vcan mutants man
all: $(PLUGIN) $(HOST_BIN) $(OMCT) $(PLATFORM) $(XPL)
xplane: $(XPL)

# The programs that print the version are rebuilt when it changes.
$(BUILD)/obj/gustcue.o $(BUILD)/host/gustcue_host.o $(BUILD)/obj/platform/main-omct.o $(BUILD)/obj/platform/main-platform.o: VERSION

# -MMD: each object (and each program below) depends on exactly the headers it includes (build/**/*.d).
DEPFLAGS := -MMD -MP

$(BUILD)/obj/%.o: src/%.c
	@mkdir -p $(@D)
	$(CC) $(DEPFLAGS) $(GC_CPPFLAGS) $(INIH_CFLAGS) $(FFTW_CFLAGS) $(ODE_CFLAGS) $(CPPFLAGS) $(GC_CFLAGS) $(CFLAGS) -pthread -c -o $@ $<

# The plugin: no SONAME (it is dlopen()ed, not linked against); only gustcue_plugin_api is exported.
# -z nodelete: it stays mapped after dlclose, so FFTW's process-wide planner state (which a cleanup
# would have to take from a host that uses FFTW itself) stays valid and is not leaked on a reload.
$(PLUGIN): $(LIB_OBJ) src/gustcue.map
	$(CC) -shared -Wl,--version-script=src/gustcue.map -Wl,-z,defs -Wl,-z,now -Wl,-z,nodelete $(GC_LDFLAGS) $(LDFLAGS) \
	    -o $@ $(LIB_OBJ) $(LIB_LIBS)

# gustcue.xpl: the five XPlugin entry points exported (src/xplane/gc_xplane.map), everything else local. The
# XPLM functions stay undefined (no -z defs): X-Plane defines them and binds them at load (-z now: all at
# once, so a missing one fails the load, not a later call). -z nodelete as for gustcue.so (FFTW's state).
$(XPL): $(XPL_OBJ) $(LIB_OBJ) src/xplane/gc_xplane.map
	@mkdir -p $(@D)
	$(CC) -shared -Wl,--version-script=src/xplane/gc_xplane.map -Wl,-z,now -Wl,-z,nodelete $(GC_LDFLAGS) $(LDFLAGS) \
	    -o $@ $(XPL_OBJ) $(LIB_OBJ) $(LIB_LIBS) -ldl

# The fake X-Plane (tests/xplane/): exports the XPLM functions (-rdynamic) and flies block 1 (the flight and util
# objects); it dlopens gustcue.xpl and gustcue.so, so it depends on both. Run by tests/xplane/test_xplane.sh.
XPL_TEST := $(BUILD)/tests/test_xplane
$(XPL_TEST): tests/xplane/test_xplane.c tests/xplane/fakexp.c $(HOST_LIB_OBJ) $(XPL) $(PLUGIN)
	@mkdir -p $(@D)
	$(CC) $(DEPFLAGS) -MF $@.d $(GC_CPPFLAGS) -Itests $(CPPFLAGS) $(GC_CFLAGS) $(CFLAGS) -rdynamic $(GC_LDFLAGS) $(LDFLAGS) \
	    -o $@ tests/xplane/test_xplane.c tests/xplane/fakexp.c $(HOST_LIB_OBJ) $(INIH_LIBS) $(SUNDIALS_LIBS) -ldl -lm

# The host links block 1 (the flight model) statically; the plugin itself is still only dlopen()ed.
HOST_OBJ     := $(HOST_SRC:host/%.c=$(BUILD)/host/%.o)
$(BUILD)/host/%.o: host/%.c
	@mkdir -p $(@D)
	$(CC) $(DEPFLAGS) $(GC_CPPFLAGS) $(CPPFLAGS) $(GC_CFLAGS) $(CFLAGS) -c -o $@ $<
$(HOST_BIN): $(HOST_OBJ) $(HOST_LIB_OBJ)
	$(CC) $(GC_CFLAGS) $(CFLAGS) $(GC_LDFLAGS) $(LDFLAGS) -o $@ $(HOST_OBJ) $(HOST_LIB_OBJ) $(INIH_LIBS) \
	    $(SUNDIALS_LIBS) -ldl -lm

# The test platform's programs (src/platform/main-*.c) link the library and the platform's objects.
$(OMCT): $(BUILD)/obj/platform/main-omct.o $(LIB_OBJ) $(PLAT_OBJ)
	$(CC) $(GC_CFLAGS) $(CFLAGS) $(GC_LDFLAGS) $(LDFLAGS) -o $@ $< $(LIB_OBJ) $(PLAT_OBJ) $(LIB_LIBS) $(PLAT_LIBS)
# The virtual motion base on a CAN bus, or in process behind the plugin for a replayed flight.
$(PLATFORM): $(BUILD)/obj/platform/main-platform.o $(LIB_OBJ) $(PLAT_OBJ)
	$(CC) $(GC_CFLAGS) $(CFLAGS) $(GC_LDFLAGS) $(LDFLAGS) -o $@ $< $(LIB_OBJ) $(PLAT_OBJ) $(LIB_LIBS) $(PLAT_LIBS)

# Unit tests link the library (and the test platform's) objects statically, so internal modules can be
# tested directly.
$(BUILD)/tests/%: tests/unit/%.c $(LIB_OBJ) $(PLAT_OBJ)
	@mkdir -p $(@D)
	$(CC) $(DEPFLAGS) -MF $@.d $(GC_CPPFLAGS) -Itests $(CMOCKA_CFLAGS) $(ODE_CFLAGS) $(CPPFLAGS) $(GC_CFLAGS) $(CFLAGS) $(GC_LDFLAGS) $(LDFLAGS) \
	    -o $@ $< $(LIB_OBJ) $(PLAT_OBJ) $(CMOCKA_LIBS) $(LIB_LIBS) $(ODE_LIBS) -ldl

# bench_frame loads the plugin through the ABI; the others link the library objects directly. All share
# bench/bench_util.h; bench_can runs the fake drives of tests/gc_fakedrives.h.
$(BUILD)/bench/bench_frame: bench/bench_frame.c
	@mkdir -p $(@D)
	$(CC) $(DEPFLAGS) -MF $@.d $(GC_CPPFLAGS) -Itests $(CPPFLAGS) $(GC_CFLAGS) $(CFLAGS) $(GC_LDFLAGS) $(LDFLAGS) -o $@ $< -ldl -lm

# bench_platform runs the ODE test platform (src/platform/): the platform's objects and libode too.
$(BUILD)/bench/bench_platform $(BUILD)/bench/bench_closedloop: $(BUILD)/bench/%: bench/%.c $(LIB_OBJ) $(PLAT_OBJ)
	@mkdir -p $(@D)
	$(CC) $(DEPFLAGS) -MF $@.d $(GC_CPPFLAGS) -Itests $(ODE_CFLAGS) $(CPPFLAGS) $(GC_CFLAGS) $(CFLAGS) $(GC_LDFLAGS) $(LDFLAGS) -o $@ $< \
	    $(LIB_OBJ) $(PLAT_OBJ) $(LIB_LIBS) $(PLAT_LIBS) -ldl

$(BUILD)/bench/%: bench/%.c $(LIB_OBJ)
	@mkdir -p $(@D)
	$(CC) $(DEPFLAGS) -MF $@.d $(GC_CPPFLAGS) -Itests $(FFTW_CFLAGS) $(CPPFLAGS) $(GC_CFLAGS) $(CFLAGS) $(GC_LDFLAGS) $(LDFLAGS) -o $@ $< \
	    $(LIB_OBJ) $(LIB_LIBS) -ldl

check: $(PLUGIN) $(HOST_BIN) $(OMCT) $(PLATFORM) $(TEST_BIN) $(XPL) $(XPL_TEST)
	@BUILD=$(BUILD) PYTHON=$(PYTHON) sh tests/run-tests.sh $(TEST_BIN)

# The sanitized pass leaves out the suites that run no C of ours (the Python tools' and the tree's): the plain
# pass runs them, and ASan cannot change their result (tests/run-tests.sh, GC_OMIT).
GC_ASAN_OMIT := can_tools canlog fit tree
check-asan:
	GC_OMIT="$(GC_ASAN_OMIT)" $(MAKE) BUILD=build/asan SAN=1 check

# Every mutant in tests/mutants/ (see its README) must be killed by the unit tests it names; they are
# built in a scratch copy under $(BUILD)/mutants. MUTANTS= picks some.
MUTANTS ?= $(sort $(wildcard tests/mutants/*.mut))
mutants:
	@BUILD=$(BUILD) PYTHON=$(PYTHON) MAKE="$(MAKE)" sh tests/mutants/run.sh $(MUTANTS)

# vcan smoke test: natively when this kernel can create a vcan interface, else inside a QEMU VM with
# Debian's kernel (tests/integration/vm/run-in-vm.sh; first run downloads ~70 MB, see there).
check-vcan-smoke:
	@if ip link add dev vcan-probe type vcan 2>/dev/null; then \
	    ip link delete dev vcan-probe; \
	    echo "check-vcan-smoke: native vcan works: running the smoke test natively"; \
	    made=; \
	    if ! ip link show dev vcan0 >/dev/null 2>&1; then ip link add dev vcan0 type vcan && made=1; fi; \
	    ip link set vcan0 up; \
	    sh tests/integration/vm/vcan-smoke.sh; rc=$$?; \
	    if [ -n "$$made" ]; then ip link delete dev vcan0; fi; \
	    exit $$rc; \
	else \
	    echo "check-vcan-smoke: no native vcan here (ip link add ... type vcan failed): running it in a VM"; \
	    BUILD=$(BUILD) sh tests/integration/vm/run-in-vm.sh sh tests/integration/vm/vcan-smoke.sh; \
	fi

# The vcan integration tests alone (make check runs them too): natively when this kernel can make a
# vcan interface, else in the VM; see tests/integration/test_vcan.sh.
check-vcan: $(PLUGIN) $(HOST_BIN) $(PLATFORM) $(XPL) $(XPL_TEST)
	@BUILD=$(BUILD) PYTHON=$(PYTHON) sh tests/integration/test_vcan.sh

bench: $(PLUGIN) $(BENCH_BIN)
	@$(BUILD)/bench/bench_frame $(PLUGIN) plugin.conf
	@echo; echo "== with [augmentation] model = full (block 2: the B-747's flight equations with CVODE) =="
	@sed 's/^model = tf/model = full/; s|^aircraft = data/|aircraft = $(CURDIR)/data/|' plugin.conf > $(BUILD)/bench/full.conf
	@$(BUILD)/bench/bench_frame $(PLUGIN) $(BUILD)/bench/full.conf
	@$(BUILD)/bench/bench_turb 2
	@$(BUILD)/bench/bench_can plugin.conf
	@$(BUILD)/bench/bench_platform
	@echo; $(BUILD)/bench/bench_closedloop plugin.conf data/platform-large.ini
	@BUILD=$(BUILD) sh bench/peers.sh

# The benchmarks of commit REV beside this tree's, alternating, in one run (bench/compare.sh).
ROUNDS ?= 3
bench-compare:
	@test -n "$(REV)" || { echo "make bench-compare REV=<commit> [ROUNDS=3]"; exit 2; }
	@BUILD=$(BUILD) sh bench/compare.sh $(REV) $(ROUNDS)

# The demo flight: the B-747 through the plugin's own turbulence, once with augmentation and once
# without; prints what the platform did (tools/demo.sh). HOST=jsbsim flies it on JSBSim's B747
# (gustcue-jsbsim, in $(BUILD)/jsbsim-venv, made on first use) instead of gustcue-host's. Only HOST given
# on make's command line counts (a HOST in the environment is often the machine's name).
DEMO_HOST := $(if $(filter command line,$(origin HOST)),$(HOST),gustcue-host)
demo: $(PLUGIN) $(HOST_BIN) $(PLATFORM) $(OMCT)
	@sh tools/demo.sh $(BUILD) $(DEMO_HOST)

# The objective motion cueing test (ICAO 9625) of the shipped plugin.conf on the closed loop (the plugin on
# the ODE platform's drives, the response measured on the cab; about 5 min): the table and its Bode plot
# (tools/omct_plot.py, Debian's python3-matplotlib).
omct: $(OMCT)
	@mkdir -p $(BUILD)/omct
	$(OMCT) --conf plugin.conf --loop closed --platform data/platform-large.ini --out $(BUILD)/omct/omct.csv
	/usr/bin/python3 tools/omct_plot.py $(BUILD)/omct/omct.csv $(BUILD)/omct/omct.png

# What make install writes besides copies: plugin.conf as installed (its aircraft file in DATADIR, its
# turbulence cache in CACHEDIR) and the pkg-config file, made from this invocation's directories.
INST := $(BUILD)/install
install-files: $(XPL)
	@mkdir -p $(INST)
	@# aircraft = data/... is relative to the conf's folder in the tree; installed it names DATADIR's copy.
	sed -e 's|^aircraft = data/|aircraft = $(DATADIR)/gustcue/data/|' \
	    $(if $(CACHEDIR),-e 's|^cache_dir = none$$|cache_dir = $(CACHEDIR)|') plugin.conf >$(INST)/plugin.conf
	grep -q '^aircraft = $(DATADIR)/gustcue/data/' $(INST)/plugin.conf || \
	    { echo "install: plugin.conf has no 'aircraft = data/...' line to point at DATADIR"; exit 1; }
	$(if $(CACHEDIR),grep -q '^cache_dir = $(CACHEDIR)$$' $(INST)/plugin.conf || \
	    { echo "install: plugin.conf has no 'cache_dir = none' line for CACHEDIR"; exit 1; })
	printf '%s\n' '# SPDX-License-Identifier: GPL-2.0-or-later' \
	    '# gustcue: the host ABI (include/gustcue/gustcue.h). The plugin is dlopen()ed, not linked:' \
	    '# no library to link; its path is the variable plugin, its configuration sysconfdir/gustcue/plugin.conf.' \
	    'prefix=$(PREFIX)' 'includedir=$(INCLUDEDIR)' 'libdir=$(LIBDIR)' 'plugindir=$${libdir}/gustcue' \
	    'plugin=$${plugindir}/gustcue.so' 'sysconfdir=$(SYSCONFDIR)' 'datadir=$(DATADIR)/gustcue' '' \
	    'Name: gustcue' 'Description: host ABI of the gustcue motion-cueing plugin (dlopen, no library)' \
	    'Version: $(VERSION)' 'Cflags: -I$${includedir}' >$(INST)/gustcue.pc
	sed -e 's|@XPLANEDIR@|$(XPLANEDIR)|g' -e 's|@VERSION@|$(VERSION)|g' tools/gustcue-xplane-link >$(INST)/gustcue-xplane-link

# PYTHON_TOOLS=0 leaves out the Python tools (their package and launchers; the man pages stay): the Debian
# package installs them with pybuild (debian/rules).
PYTHON_TOOLS ?= 1
# A recorded CAN log and its conf to try the tools on (data/examples/README.md).
EXAMPLES := $(sort $(wildcard data/examples/*))
install: $(PLUGIN) $(HOST_BIN) $(OMCT) $(PLATFORM) $(XPL) install-files
	$(INSTALL) -d $(DESTDIR)$(LIBDIR)/gustcue $(DESTDIR)$(BINDIR) $(DESTDIR)$(SYSCONFDIR)/gustcue \
	    $(DESTDIR)$(INCLUDEDIR)/gustcue $(DESTDIR)$(MANDIR)/man1 $(DESTDIR)$(DATADIR)/gustcue/data \
	    $(DESTDIR)$(PKGCONFIGDIR) $(DESTDIR)$(XPLANEDIR)/lin_x64 $(if $(CACHEDIR),$(DESTDIR)$(CACHEDIR))
	$(INSTALL) -m 0644 $(PLUGIN) $(DESTDIR)$(LIBDIR)/gustcue/gustcue.so
	$(INSTALL) -m 0644 $(XPL) $(DESTDIR)$(XPLANEDIR)/lin_x64/gustcue.xpl
	$(INSTALL) -m 0755 $(HOST_BIN) $(DESTDIR)$(BINDIR)/gustcue-host
	$(INSTALL) -m 0755 $(OMCT) $(DESTDIR)$(BINDIR)/gustcue-omct
	$(INSTALL) -m 0755 $(PLATFORM) $(DESTDIR)$(BINDIR)/gustcue-platform
	$(INSTALL) -m 0755 $(INST)/gustcue-xplane-link $(DESTDIR)$(BINDIR)/gustcue-xplane-link
	$(INSTALL) -m 0644 $(wildcard data/*.ini) $(DESTDIR)$(DATADIR)/gustcue/data/
	$(INSTALL) -d $(DESTDIR)$(DATADIR)/gustcue/examples
	$(INSTALL) -m 0644 $(EXAMPLES) $(DESTDIR)$(DATADIR)/gustcue/examples/
	@# plugin.conf is the system's own once installed: it is installed only where none is; one that differs
	@# from this release's (edited) is kept, ours goes beside it as plugin.conf.new, and install says so (as
	@# dpkg does with a conffile).
	@c=$(DESTDIR)$(SYSCONFDIR)/gustcue/plugin.conf; \
	if [ ! -e "$$c" ]; then $(INSTALL) -m 0644 $(INST)/plugin.conf "$$c" && echo "install: $$c"; \
	elif cmp -s $(INST)/plugin.conf "$$c"; then rm -f "$$c.new"; \
	else $(INSTALL) -m 0644 $(INST)/plugin.conf "$$c.new" && \
	    echo "install: $$c differs from this release's (edited?): kept; the new one is $$c.new"; fi
	$(INSTALL) -m 0644 include/gustcue/gustcue.h $(DESTDIR)$(INCLUDEDIR)/gustcue/gustcue.h
	$(INSTALL) -m 0644 $(INST)/gustcue.pc $(DESTDIR)$(PKGCONFIGDIR)/gustcue.pc
	$(INSTALL) -m 0644 $(MAN_PAGES) $(DESTDIR)$(MANDIR)/man1/
	$(INSTALL) -m 0644 tools/gustcue.dbc $(DESTDIR)$(DATADIR)/gustcue/gustcue.dbc
ifneq ($(PYTHON_TOOLS),0)
	$(INSTALL) -d $(DESTDIR)$(PYTOOLSDIR)/gustcue_tools
	$(INSTALL) -m 0644 tools/gustcue_tools/*.py $(DESTDIR)$(PYTOOLSDIR)/gustcue_tools/
	@for t in $(PY_TOOLS); do \
	    m=$$(sed -n 's/^[[:space:]]*from gustcue_tools\.\([a-z_]*\) import main.*/\1/p' tools/$$t | head -n 1); \
	    test -n "$$m" || { echo "install: tools/$$t: no 'from gustcue_tools.MODULE import main'"; exit 1; }; \
	    printf '%s\n' "#!$(INSTALL_PYTHON)" "# SPDX-License-Identifier: GPL-2.0-or-later" \
	        "# $$t, installed by gustcue's make install: the module gustcue_tools.$$m in $(PYTOOLSDIR)." \
	        "import sys" "sys.path.insert(0, '$(PYTOOLSDIR)')" "sys.dont_write_bytecode = True" \
	        "from gustcue_tools.$$m import main" "sys.exit(main())" >$(DESTDIR)$(BINDIR)/$$t; \
	    chmod 0755 $(DESTDIR)$(BINDIR)/$$t; \
	done
endif

# The X-Plane plugin into an X-Plane installation: make install-xplane XPLANE="/path/to/X-Plane 12" (then put a
# plugin.conf beside lin_x64/, or use the system one; README, "X-Plane"). An installed copy (make install, the
# gustcue-xplane package) is linked in with gustcue-xplane-link instead.
install-xplane: $(XPL)
	@test -n "$(XPLANE)" || { echo 'make install-xplane XPLANE="/path/to/X-Plane 12"'; exit 2; }
	$(INSTALL) -d "$(XPLANE)/Resources/plugins/gustcue/lin_x64"
	$(INSTALL) -m 0755 $(XPL) "$(XPLANE)/Resources/plugins/gustcue/lin_x64/gustcue.xpl"

# Removes what install put there; a plugin.conf that differs from this release's (edited) stays, and says so.
uninstall: install-files
	rm -f $(DESTDIR)$(LIBDIR)/gustcue/gustcue.so $(DESTDIR)$(BINDIR)/gustcue-host $(DESTDIR)$(BINDIR)/gustcue-omct \
	    $(DESTDIR)$(BINDIR)/gustcue-platform $(DESTDIR)$(BINDIR)/gustcue-xplane-link \
	    $(DESTDIR)$(INCLUDEDIR)/gustcue/gustcue.h $(DESTDIR)$(PKGCONFIGDIR)/gustcue.pc \
	    $(DESTDIR)$(XPLANEDIR)/lin_x64/gustcue.xpl $(addprefix $(DESTDIR)$(DATADIR)/gustcue/data/,$(notdir $(wildcard data/*.ini))) \
	    $(addprefix $(DESTDIR)$(BINDIR)/,$(PY_TOOLS)) $(addprefix $(DESTDIR)$(MANDIR)/man1/,$(notdir $(MAN_PAGES)))
	rm -rf $(DESTDIR)$(PYTOOLSDIR)/gustcue_tools
	rm -f $(DESTDIR)$(DATADIR)/gustcue/gustcue.dbc $(addprefix $(DESTDIR)$(DATADIR)/gustcue/examples/,$(notdir $(EXAMPLES)))
	@c=$(DESTDIR)$(SYSCONFDIR)/gustcue/plugin.conf; rm -f "$$c.new"; \
	if [ -e "$$c" ] && ! cmp -s $(INST)/plugin.conf "$$c"; then echo "uninstall: $$c differs from this release's: kept"; \
	else rm -f "$$c"; fi
	@for d in $(DESTDIR)$(PYTOOLSDIR) $(DESTDIR)$(DATADIR)/gustcue/data $(DESTDIR)$(DATADIR)/gustcue/examples $(DESTDIR)$(DATADIR)/gustcue \
	    $(DESTDIR)$(LIBDIR)/gustcue $(DESTDIR)$(XPLANEDIR)/lin_x64 \
	    $(DESTDIR)$(XPLANEDIR) $(DESTDIR)$(PREFIX)/lib/gustcue $(DESTDIR)$(PKGCONFIGDIR) \
	    $(DESTDIR)$(SYSCONFDIR)/gustcue $(DESTDIR)$(INCLUDEDIR)/gustcue $(if $(CACHEDIR),$(DESTDIR)$(CACHEDIR)); do \
	    rmdir "$$d" 2>/dev/null || true; \
	done

# The man pages man/*.1 from the programs' --help (man/mkman.sh, help2man): after a change to an option.
man: $(HOST_BIN) $(OMCT) $(PLATFORM)
	sh man/mkman.sh $(BUILD) man

deps:
	sh tools/install-deps

# The Debian packages (debian/, README "Install"): dpkg-buildpackage on a copy of this tree, then lintian and
# blhc (tools/deb/build.sh); the .debs in $(BUILD)/deb. tools/deb/apt-test.sh installs, upgrades and purges them.
deb:
	sh tools/deb/build.sh $(BUILD)/deb

# make fuzz: the libFuzzer targets with clang under ASan + UBSan (fuzz/fuzz.mk, fuzz/README.md; "-": a
# partial copy of the tree without fuzz/, as make mutants builds, still builds the rest).
-include fuzz/fuzz.mk

-include $(LIB_OBJ:.o=.d) $(XPL_OBJ:.o=.d) $(XPL_TEST).d $(PLAT_OBJ:.o=.d) $(BUILD)/obj/platform/main-omct.d $(BUILD)/obj/platform/main-platform.d $(HOST_OBJ:.o=.d) $(addsuffix .d,$(TEST_BIN) $(BENCH_BIN))

clean:
	rm -rf build

# The C firmware template. `make all` (what tools/test runs) builds and tests every variant:
#   packages      gcc-avr, avr-libc, libsimavr-dev, gcc-arm-none-eabi from Debian when missing
#                 (tools/need-packages: apt-get as root, else a message)
#   gen           cantools' C for regen.dbc, double (build/gen) and float (build/gen-float, cantools
#                 --use-float), and regen_meta.h (version, cycle times, scales and ranges), all
#                 generated from the DBC, never copied by hand
#   check-gen-meta  gen_meta.py refuses a DBC whose signed <= 8-bit signals cantools' C would
#                 decode wrongly where int8_t is 16 bits
#   check-no-char the core and the C2000 layer use no `char` (16 bits on a C28x, 8 on the proxy)
#   host          build/host/regen-ecu-c, the node on SocketCAN (gcc)
#   test          the tests on the host (double), and the shim's bus-health parsing; with
#                 RECORDING=frames.log the recording check too
#   test-float    the same on the float path (REGEN_FLOAT=1, cantools --use-float)
#   test-u8x16    uint8_t and int8_t 16 bits wide, as C2000Ware makes them on a C28x, under
#                 -fsanitize=undefined,address,float-cast-overflow; double and float paths
#   test-san      the ordinary build under the same sanitizers
#   test-avr      avr-gcc (16-bit int, 32-bit double) on an ATmega2560 under simavr, the
#                 recording fed to it
#   arm           the core for a Cortex-M4F with arm-none-eabi-gcc, double and float, linked into
#                 a minimal image (64 KB / 16 KB), and its size; the float image holds no
#                 soft-double routine (checked)
# Not in `all`: `make bench` (BENCHMARKS.md, "C firmware template"), `make check-driverlib
# C2000WARE=<c2000ware-core-sdk checkout>` (the fake's declarations against TI's).
# PYTHON must have cantools (tools/venv gives the project's pinned one).
DBC ?= ../dbc/regen.dbc
PYTHON ?= python3
BUILD ?= build
CC ?= gcc
ARM_CC ?= arm-none-eabi-gcc
ARM_SIZE ?= arm-none-eabi-size
ARM_NM ?= arm-none-eabi-nm
AVR_CC ?= avr-gcc
AVR_SIZE ?= avr-size
RECORDING ?=

GEN := $(BUILD)/gen
GENF := $(BUILD)/gen-float
CORE := src/e2e.c src/supervisor.c src/law.c src/session.c src/node.c
C2000 := c2000/regen_c2000.c
TESTS := test/test_core.c test/test_c2000.c test/frames.c test/c2000_fake/fake_driverlib.c
SRC_HDRS := $(wildcard src/*.h c2000/*.h test/*.h test/c2000_fake/*.h test/u8x16/*.h avr/*.h)
WARN := -std=c99 -Wall -Wextra -Werror -Wshadow -Wdouble-promotion -Wconversion -Wno-sign-conversion
TEST_WARN := -std=c99 -Wall -Wextra -Werror -Wshadow
# cantools' code is compiled as generated, with the warnings it is written for.
GEN_WARN := -std=c99 -Wall -Werror
SAN := -fsanitize=undefined,address,float-cast-overflow -fno-sanitize-recover=all -fno-omit-frame-pointer
U8X16 := -include test/u8x16/u8x16.h
INC := -Isrc -Ic2000 -Itest -Itest/c2000_fake -Iavr

.PHONY: all packages gen check-gen-meta check-no-char host test test-float test-u8x16 test-san test-avr \
	arm bench check-driverlib clean
all: packages gen check-gen-meta check-no-char host test test-float test-u8x16 test-san test-avr arm

packages:
	@tools/need-packages

gen: $(GEN)/regen.c $(GEN)/regen_meta.h $(GENF)/regen.c $(GENF)/regen_meta.h

$(GEN)/regen.c $(GEN)/regen.h &: $(DBC)
	@mkdir -p $(GEN)
	$(PYTHON) -m cantools generate_c_source $(DBC) -o $(GEN)
$(GENF)/regen.c $(GENF)/regen.h &: $(DBC)
	@mkdir -p $(GENF)
	$(PYTHON) -m cantools generate_c_source --use-float $(DBC) -o $(GENF)
$(BUILD)/%/regen_meta.h: $(DBC) tools/gen_meta.py
	@mkdir -p $(dir $@)
	$(PYTHON) tools/gen_meta.py $(DBC) $@

check-gen-meta:
	@out=$$($(PYTHON) tools/gen_meta.py test/fixtures/signed8.dbc $(BUILD)/signed8_meta.h 2>&1) && \
		{ echo "gen_meta.py accepted signed 8-bit signals"; exit 1; }; \
		echo "$$out" | grep -q 'Narrow.Small (6 bits), Narrow.Byte (8 bits)' || { echo "$$out"; exit 1; }; \
		echo "gen_meta.py refuses signed signals of <= 8 bits (test/fixtures/signed8.dbc)"

check-no-char:
	@for f in $(CORE) $(C2000) src/*.h c2000/*.h; do \
		if $(CC) -fpreprocessed -dD -E -P $$f 2>/dev/null | grep -nw char; then \
			echo "$$f uses char: 16 bits on a C28x, 8 on the u8x16 proxy (test/u8x16/u8x16.h)"; exit 1; fi; \
	done; echo "no char in the core or the C2000 layer"

# ---- the test builds: one directory per variant -----------------------------------------------
# $(1) variant, $(2) compiler, $(3) compiler flags, $(4) generated-code directory, $(5) extra
# flags for cantools' regen.c, $(6) extra sources, $(7) the binary
define test_variant
$(BUILD)/$(1)/src/%.o: src/%.c $(SRC_HDRS) $(4)/regen.h $(4)/regen_meta.h
	@mkdir -p $$(dir $$@)
	$(2) $(3) $(WARN) $(INC) -I$(4) -c $$< -o $$@
$(BUILD)/$(1)/c2000/%.o: c2000/%.c $(SRC_HDRS) $(4)/regen.h $(4)/regen_meta.h
	@mkdir -p $$(dir $$@)
	$(2) $(3) $(WARN) $(INC) -I$(4) -c $$< -o $$@
$(BUILD)/$(1)/test/%.o: test/%.c $(SRC_HDRS) $(4)/regen.h $(4)/regen_meta.h
	@mkdir -p $$(dir $$@)
	$(2) $(3) $(TEST_WARN) $(INC) -I$(4) -c $$< -o $$@
$(BUILD)/$(1)/avr/%.o: avr/%.c $(SRC_HDRS)
	@mkdir -p $$(dir $$@)
	$(2) $(3) $(TEST_WARN) $(INC) -c $$< -o $$@
$(BUILD)/$(1)/regen.o: $(4)/regen.c $(4)/regen.h
	@mkdir -p $$(dir $$@)
	$(2) $(3) $(5) $(GEN_WARN) -I$(4) -c $$< -o $$@
$(1)_OBJS := $(patsubst %.c,$(BUILD)/$(1)/%.o,$(CORE) $(C2000) $(TESTS) $(6)) $(BUILD)/$(1)/regen.o
$(BUILD)/$(1)/$(7): $$($(1)_OBJS)
	$(2) $(3) $$^ -o $$@
endef

HOST_FLAGS := -O2 -g
FLOAT := -DREGEN_FLOAT=1
U8X16_GEN := -include test/u8x16/u8x16_cantools.h
$(eval $(call test_variant,host,$(CC),$(HOST_FLAGS),$(GEN),,,test_core))
$(eval $(call test_variant,float,$(CC),$(HOST_FLAGS) $(FLOAT),$(GENF),,,test_core))
$(eval $(call test_variant,u8x16,$(CC),-O1 -g $(SAN) $(U8X16),$(GEN),$(U8X16_GEN),,test_core))
$(eval $(call test_variant,u8x16-float,$(CC),-O1 -g $(SAN) $(U8X16) $(FLOAT),$(GENF),$(U8X16_GEN),,test_core))
$(eval $(call test_variant,san,$(CC),-O1 -g $(SAN),$(GEN),,,test_core))
# avr-gcc: 16-bit int and 32-bit double (avr-gcc 5's double is float), an ATmega2560.
AVR_FLAGS := -mmcu=atmega2560 -Os -ffunction-sections -fdata-sections -Wl,--gc-sections
$(eval $(call test_variant,avr,$(AVR_CC),$(AVR_FLAGS),$(GEN),,avr/avr_io.c,test_core.elf))

test: $(BUILD)/host/test_core $(BUILD)/host/test_canhealth
	$(BUILD)/host/test_core $(RECORDING)
	$(BUILD)/host/test_canhealth
test-float: $(BUILD)/float/test_core
	$(BUILD)/float/test_core $(RECORDING)
test-u8x16: $(BUILD)/u8x16/test_core $(BUILD)/u8x16-float/test_core
	$(BUILD)/u8x16/test_core $(RECORDING)
	$(BUILD)/u8x16-float/test_core $(RECORDING)
test-san: $(BUILD)/san/test_core
	$(BUILD)/san/test_core $(RECORDING)

$(BUILD)/run_avr: avr/run_avr.c avr/semihost.h
	@mkdir -p $(BUILD)
	$(CC) -O2 -Wall -Wextra -Werror -Iavr -I/usr/include/simavr $< -lsimavr -o $@
test-avr: $(BUILD)/avr/test_core.elf $(BUILD)/run_avr
	@$(AVR_SIZE) $(BUILD)/avr/test_core.elf
	$(BUILD)/run_avr $(BUILD)/avr/test_core.elf $(RECORDING)

host: $(BUILD)/host/regen-ecu-c
HOST_CORE := $(patsubst %.c,$(BUILD)/host/%.o,$(CORE)) $(BUILD)/host/regen.o
# The shim's bus-health reading (error frames, rtnetlink), under the sanitizers.
$(BUILD)/host/test_canhealth: test/test_canhealth.c host/canhealth.c host/canhealth.h $(CORE) $(GEN)/regen.c $(SRC_HDRS)
	$(CC) $(HOST_FLAGS) $(SAN) $(TEST_WARN) $(INC) -Ihost -I$(GEN) test/test_canhealth.c host/canhealth.c \
		$(CORE) $(GEN)/regen.c -o $@
$(BUILD)/host/regen-ecu-c: host/socketcan.c host/canhealth.c host/canhealth.h $(HOST_CORE) $(SRC_HDRS)
	$(CC) $(HOST_FLAGS) $(WARN) -Wno-conversion $(INC) -I$(GEN) host/socketcan.c host/canhealth.c $(HOST_CORE) -o $@

# ---- arm: a Cortex-M4F image, double and float paths -----------------------------------------
ARM_FLAGS := -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -Os -ffunction-sections -fdata-sections \
	-ffreestanding -Iarm/include
# $(1) variant, $(2) extra flags, $(3) generated-code directory
define arm_variant
$(BUILD)/$(1)/%.o: src/%.c $(SRC_HDRS) $(3)/regen.h $(3)/regen_meta.h
	@mkdir -p $$(dir $$@)
	$(ARM_CC) $(ARM_FLAGS) $(2) $(WARN) $(INC) -I$(3) -c $$< -o $$@
$(BUILD)/$(1)/%.o: arm/%.c $(SRC_HDRS) $(3)/regen.h $(3)/regen_meta.h
	@mkdir -p $$(dir $$@)
	$(ARM_CC) $(ARM_FLAGS) $(2) $(WARN) $(INC) -I$(3) -c $$< -o $$@
$(BUILD)/$(1)/regen.o: $(3)/regen.c $(3)/regen.h
	@mkdir -p $$(dir $$@)
	$(ARM_CC) $(ARM_FLAGS) $(2) $(GEN_WARN) -I$(3) -c $$< -o $$@
$(BUILD)/$(1)/regen-node.elf: $(patsubst src/%.c,$(BUILD)/$(1)/%.o,$(CORE)) $(BUILD)/$(1)/regen.o \
		$(BUILD)/$(1)/board_stub.o $(BUILD)/$(1)/libc_min.o arm/link.ld
	$(ARM_CC) $(ARM_FLAGS) -nostdlib -nostartfiles -Wl,--gc-sections -T arm/link.ld \
		$$(filter %.o,$$^) -lgcc -o $$@
endef
$(eval $(call arm_variant,arm,,$(GEN)))
$(eval $(call arm_variant,arm-float,$(FLOAT),$(GENF)))
# The soft-float routines of libgcc that mean double arithmetic on a single-precision FPU.
SOFT_DOUBLE := ' (__aeabi_d[a-z0-9]*|__aeabi_[il2u]*2d|__(add|sub|mul|div|neg|extendsf|truncdfsf|fix|fixuns|float|floatun|cmp|eq|ne|lt|le|gt|ge|unord)[a-z]*df[0-9])$$'
arm: $(BUILD)/arm/regen-node.elf $(BUILD)/arm-float/regen-node.elf
	@echo "C template on a Cortex-M4F (flash = text + data, RAM = data + bss; 64 KB / 16 KB), double and float paths:"
	$(ARM_SIZE) $^
	@n=$$($(ARM_NM) $(BUILD)/arm/regen-node.elf | grep -cE $(SOFT_DOUBLE)); \
		echo "double path: $$n soft-double routines linked"
	@if $(ARM_NM) $(BUILD)/arm-float/regen-node.elf | grep -E $(SOFT_DOUBLE); then \
		echo "the float image links soft-double routines (above): some double arithmetic is left"; exit 1; fi; \
		echo "float path: no soft-double routine linked"

# ---- not in all ------------------------------------------------------------------------------
bench:
	@tools/need-packages --bench
	@$(MAKE) --no-print-directory -f bench/bench.mk BUILD=$(BUILD) GEN=$(GEN) GENF=$(GENF) PYTHON=$(PYTHON) DBC=$(DBC)

check-driverlib:
	@test -n "$(C2000WARE)" || { echo "usage: make check-driverlib C2000WARE=<c2000ware-core-sdk checkout>"; exit 2; }
	$(PYTHON) tools/check_driverlib.py $(C2000WARE) test/c2000_fake/driverlib.h $(CC)

clean:
	rm -rf $(BUILD)

# The C firmware template. Targets:
#   make gen    cantools' C for regen.dbc (build/gen/regen.[ch]) and regen_meta.h (version, cycle
#               times, scales and ranges), both generated from the DBC, never copied by hand
#   make host   build/host/regen-ecu-c, the node on SocketCAN (gcc)
#   make test   the core's tests on the host (add RECORDING=frames.log to check a bench log too)
#   make arm    the core for a Cortex-M4F with arm-none-eabi-gcc (build/arm/libregen_node.a), linked
#               into a minimal image (build/arm/regen-node.elf, 64 KB / 16 KB), and its size
# PYTHON must have cantools (tools/venv gives the project's pinned one).
DBC ?= ../dbc/regen.dbc
PYTHON ?= python3
BUILD ?= build
CC ?= gcc
ARM_CC ?= arm-none-eabi-gcc
ARM_AR ?= arm-none-eabi-ar
ARM_SIZE ?= arm-none-eabi-size

GEN := $(BUILD)/gen
CORE := src/e2e.c src/supervisor.c src/law.c src/node.c
HDRS := $(wildcard src/*.h) $(GEN)/regen.h $(GEN)/regen_meta.h
WARN := -std=c99 -Wall -Wextra -Werror -Wshadow -Wdouble-promotion -Wconversion -Wno-sign-conversion
INC := -Isrc -I$(GEN)
# cantools' code is compiled as generated, with the warnings it is written for.
GEN_FLAGS := -std=c99 -Wall -Werror

.PHONY: all gen host test arm clean
all: host test arm

gen: $(GEN)/regen.c $(GEN)/regen_meta.h

$(GEN)/regen.c $(GEN)/regen.h: $(DBC)
	@mkdir -p $(GEN)
	$(PYTHON) -m cantools generate_c_source $(DBC) -o $(GEN)

$(GEN)/regen_meta.h: $(DBC) tools/gen_meta.py
	@mkdir -p $(GEN)
	$(PYTHON) tools/gen_meta.py $(DBC) $@

$(BUILD)/host/%.o: src/%.c $(HDRS)
	@mkdir -p $(BUILD)/host
	$(CC) -O2 -g $(WARN) $(INC) -c $< -o $@

$(BUILD)/host/regen.o: $(GEN)/regen.c $(GEN)/regen.h
	@mkdir -p $(BUILD)/host
	$(CC) -O2 -g $(GEN_FLAGS) $(INC) -c $< -o $@

HOST_OBJS := $(patsubst src/%.c,$(BUILD)/host/%.o,$(CORE)) $(BUILD)/host/regen.o

host: $(BUILD)/host/regen-ecu-c
$(BUILD)/host/regen-ecu-c: host/socketcan.c $(HOST_OBJS) $(HDRS)
	$(CC) -O2 -g $(WARN) -Wno-conversion $(INC) host/socketcan.c $(HOST_OBJS) -o $@

$(BUILD)/host/test_core: test/test_core.c $(HOST_OBJS) $(HDRS)
	$(CC) -O2 -g -std=c99 -Wall -Wextra -Werror $(INC) test/test_core.c $(HOST_OBJS) -o $@

test: $(BUILD)/host/test_core
	$(BUILD)/host/test_core $(RECORDING)

ARM_FLAGS := -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -Os -ffunction-sections -fdata-sections \
	-ffreestanding -Iarm/include
$(BUILD)/arm/%.o: src/%.c $(HDRS)
	@mkdir -p $(BUILD)/arm
	$(ARM_CC) $(ARM_FLAGS) $(WARN) $(INC) -c $< -o $@
$(BUILD)/arm/%.o: arm/%.c $(HDRS)
	@mkdir -p $(BUILD)/arm
	$(ARM_CC) $(ARM_FLAGS) $(WARN) $(INC) -c $< -o $@
$(BUILD)/arm/regen.o: $(GEN)/regen.c $(GEN)/regen.h
	@mkdir -p $(BUILD)/arm
	$(ARM_CC) $(ARM_FLAGS) $(GEN_FLAGS) $(INC) -c $< -o $@

arm: $(BUILD)/arm/regen-node.elf
$(BUILD)/arm/libregen_node.a: $(patsubst src/%.c,$(BUILD)/arm/%.o,$(CORE)) $(BUILD)/arm/regen.o
	rm -f $@
	$(ARM_AR) rcs $@ $^
$(BUILD)/arm/regen-node.elf: $(BUILD)/arm/board_stub.o $(BUILD)/arm/libc_min.o $(BUILD)/arm/libregen_node.a arm/link.ld
	$(ARM_CC) $(ARM_FLAGS) -nostdlib -nostartfiles -Wl,--gc-sections -T arm/link.ld \
		$(BUILD)/arm/board_stub.o $(BUILD)/arm/libc_min.o $(BUILD)/arm/libregen_node.a -lgcc -o $@
	@echo "C template on a Cortex-M4F (flash = text + data, RAM = data + bss; 64 KB / 16 KB):"
	$(ARM_SIZE) $@

clean:
	rm -rf $(BUILD)

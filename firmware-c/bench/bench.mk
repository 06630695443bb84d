# Builds the step benchmark (bench/step_bench.c) for the host and for a Cortex-M4F, double and
# float paths, then runs bench/run_bench.py: callgrind on the host, QEMU -icount on the M4F.
# Called by `make bench` with BUILD, GEN, GENF, PYTHON set.
B := $(BUILD)/bench
CORE := src/e2e.c src/supervisor.c src/law.c src/session.c src/node.c
INC := -Isrc
ARM_FLAGS := -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -Os -ffunction-sections -fdata-sections \
	-ffreestanding -Iarm/include -nostdlib -nostartfiles -Wl,--gc-sections -T arm/link.ld
HOSTS := $(B)/host-double/step_bench $(B)/host-float/step_bench
ARMS := $(B)/arm-double/step_bench.elf $(B)/arm-float/step_bench.elf

run: $(HOSTS) $(ARMS)
	$(PYTHON) bench/run_bench.py $(B)

$(B)/host-double/step_bench: bench/step_bench.c $(CORE) $(GEN)/regen.c
	@mkdir -p $(dir $@)
	gcc -O2 -g $(INC) -I$(GEN) $^ -o $@
$(B)/host-float/step_bench: bench/step_bench.c $(CORE) $(GENF)/regen.c
	@mkdir -p $(dir $@)
	gcc -O2 -g -DREGEN_FLOAT=1 $(INC) -I$(GENF) $^ -o $@
$(B)/arm-double/step_bench.elf: bench/step_bench.c bench/startup.c arm/libc_min.c $(CORE) $(GEN)/regen.c arm/link.ld
	@mkdir -p $(dir $@)
	arm-none-eabi-gcc $(ARM_FLAGS) $(INC) -I$(GEN) $(filter %.c,$^) -lgcc -o $@
$(B)/arm-float/step_bench.elf: bench/step_bench.c bench/startup.c arm/libc_min.c $(CORE) $(GENF)/regen.c arm/link.ld
	@mkdir -p $(dir $@)
	arm-none-eabi-gcc $(ARM_FLAGS) -DREGEN_FLOAT=1 $(INC) -I$(GENF) $(filter %.c,$^) -lgcc -o $@

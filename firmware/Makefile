# dpp_robot firmware for the Arduino Mega 1280 (ATmega1280, 16 MHz), built with plain
# avr-gcc against Debian's arduino-core-avr; the simavr harness and the native test
# binary are built from the same sources.  `make -C firmware` builds all three.
ARDUINO_DIR ?= /usr/share/arduino/hardware/arduino/avr
CORE := $(ARDUINO_DIR)/cores/arduino
VARIANT := $(ARDUINO_DIR)/variants/mega
MCU := atmega1280
F_CPU := 16000000UL
B := build

AVR_FLAGS := -mmcu=$(MCU) -DF_CPU=$(F_CPU) -DARDUINO=10819 -DARDUINO_AVR_MEGA -DARDUINO_ARCH_AVR \
	-DSERIAL_TX_BUFFER_SIZE=128 -DSERIAL_RX_BUFFER_SIZE=128 \
	-Os -Wall -ffunction-sections -fdata-sections -flto -I$(CORE) -I$(VARIANT) -Isrc
AVR_CFLAGS := $(AVR_FLAGS) -std=gnu11
AVR_CXXFLAGS := $(AVR_FLAGS) -std=gnu++11 -fno-exceptions -fno-threadsafe-statics -fpermissive
CORE_C := wiring.c wiring_digital.c wiring_analog.c WInterrupts.c hooks.c
CORE_CXX := main.cpp HardwareSerial.cpp HardwareSerial0.cpp Print.cpp abi.cpp new.cpp
FW_C := src/cobs.c src/proto.c src/ir.c src/robot.c src/sha256.c src/hmac.c
CORE_OBJ := $(CORE_C:%.c=$(B)/core/%.o) $(CORE_CXX:%.cpp=$(B)/core/%.o)
FW_OBJ := $(FW_C:src/%.c=$(B)/avr/%.o) $(B)/avr/dpp_robot.o

HOST_CFLAGS := -std=gnu11 -O2 -Wall -Wextra -Isrc
SIMAVR_INC ?= /usr/include/simavr

all: $(B)/dpp_robot.elf $(B)/dpp_robot.hex $(B)/fw_native $(B)/dpp_harness size

$(B)/core/%.o: $(CORE)/%.c | $(B)/core
	avr-gcc $(AVR_CFLAGS) -c $< -o $@
$(B)/core/%.o: $(CORE)/%.cpp | $(B)/core
	avr-g++ $(AVR_CXXFLAGS) -c $< -o $@
$(B)/avr/%.o: src/%.c src/*.h | $(B)/avr
	avr-gcc $(AVR_CFLAGS) -c $< -o $@
# SHA-256 at -O2, for speed: a MAC is on the loop's path (its cycles: docs/firmware.md).
$(B)/avr/sha256.o: AVR_CFLAGS += -O2
$(B)/avr/dpp_robot.o: src/dpp_robot.cpp src/*.h | $(B)/avr
	avr-g++ $(AVR_CXXFLAGS) -c $< -o $@
$(B)/libcore.a: $(CORE_OBJ)
	avr-gcc-ar rcs $@ $^
$(B)/dpp_robot.elf: $(FW_OBJ) $(B)/libcore.a
	avr-gcc $(AVR_FLAGS) -Wl,--gc-sections $(FW_OBJ) $(B)/libcore.a -lm -o $@
$(B)/dpp_robot.hex: $(B)/dpp_robot.elf
	avr-objcopy -O ihex -R .eeprom $< $@

# The native test binary: the protocol, the IR tables and the motion logic on the host.
$(B)/fw_native: $(FW_C) test/fw_native.c src/*.h test/host/util/crc16.h | $(B)
	gcc $(HOST_CFLAGS) -Itest/host $(FW_C) test/fw_native.c -o $@

# The simavr harness: the firmware image on simavr's atmega1280 core.
$(B)/dpp_harness: harness/harness.c src/ir.c src/*.h | $(B)
	gcc $(HOST_CFLAGS) -D_GNU_SOURCE -I$(SIMAVR_INC) -Itest/host harness/harness.c src/ir.c \
		-DF_CPU_HZ=16000000L -lsimavr -lsimavrparts -lpthread -lutil -o $@

# What a MAC costs in cycles, in simavr's atmega1280 (docs/firmware.md).
$(B)/hmac_cycles.elf: test/hmac_cycles.c src/hmac.c src/sha256.c src/proto.c src/cobs.c src/*.h | $(B)
	avr-gcc $(AVR_CFLAGS) -O2 -c src/sha256.c -o $(B)/hmac_cycles_sha256.o
	avr-gcc $(AVR_CFLAGS) test/hmac_cycles.c src/hmac.c src/proto.c src/cobs.c \
		$(B)/hmac_cycles_sha256.o -o $@
hmac-cycles: $(B)/hmac_cycles.elf
	simavr -m $(MCU) -f 16000000 $<

size: $(B)/dpp_robot.elf
	avr-size -C --mcu=$(MCU) $<

$(B) $(B)/core $(B)/avr:
	mkdir -p $@

clean:
	rm -rf $(B)

.PHONY: all size clean hmac-cycles

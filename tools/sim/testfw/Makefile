# Builds the simulator's probe sketch against the Debian Arduino core (no PlatformIO needed).
ROOT := $(abspath $(dir $(lastword $(MAKEFILE_LIST)))/../../..)
OUT ?= $(ROOT)/build/sim/probe
AVR := /usr/share/arduino/hardware/arduino/avr
CORE := $(AVR)/cores/arduino
WIRE := $(AVR)/libraries/Wire/src
FLAGS := -mmcu=atmega328p -DF_CPU=16000000L -DARDUINO=10819 -DARDUINO_AVR_UNO -DARDUINO_ARCH_AVR \
         -Os -ffunction-sections -fdata-sections -I$(CORE) -I$(AVR)/variants/standard -I$(WIRE) -I$(WIRE)/utility
# WString.cpp does not compile with avr-gcc 5.4 and the sketch uses no String.
CORE_SOURCES := $(filter-out %/WString.cpp,$(wildcard $(CORE)/*.c $(CORE)/*.cpp)) $(WIRE)/Wire.cpp $(WIRE)/utility/twi.c
OBJECTS := $(patsubst $(AVR)/%,$(OUT)/obj/%.o,$(CORE_SOURCES)) $(OUT)/obj/sim_probe.cpp.o

$(OUT)/sim_probe.elf: $(OBJECTS)
	avr-gcc -mmcu=atmega328p -Os -Wl,--gc-sections -o $@ $^ -lm

$(OUT)/obj/%.c.o: $(AVR)/%.c
	@mkdir -p $(dir $@)
	avr-gcc $(FLAGS) -std=gnu11 -w -c -o $@ $<

$(OUT)/obj/%.cpp.o: $(AVR)/%.cpp
	@mkdir -p $(dir $@)
	avr-g++ $(FLAGS) -std=gnu++11 -fno-exceptions -fno-threadsafe-statics -fpermissive -w -c -o $@ $<

$(OUT)/obj/sim_probe.cpp.o: $(ROOT)/tools/sim/testfw/sim_probe.cpp
	@mkdir -p $(dir $@)
	avr-g++ $(FLAGS) -std=gnu++11 -fno-exceptions -fno-threadsafe-statics -Wall -c -o $@ $<

# Builds the simulator into build/sim/ (run from anywhere: make -C tools/sim).
ROOT := $(abspath $(dir $(lastword $(MAKEFILE_LIST)))/../..)
OUT ?= $(ROOT)/build/sim
CFLAGS ?= -O2 -g
CFLAGS += -std=gnu11 -Wall -Wextra -I/usr/include/simavr
# The shared libsimavr already pulls in libelf.so.1; -lelf is only needed (and only works)
# where libelf-dev is installed.
LDLIBS := -lsimavr $(shell echo 'int main(void){return 0;}' | $(CC) -x c - -lelf -o /dev/null 2>/dev/null && echo -lelf)
SOURCES := $(wildcard $(ROOT)/tools/sim/src/*.c)
HEADERS := $(wildcard $(ROOT)/tools/sim/src/*.h)

$(OUT)/uno-sim-bin: $(SOURCES) $(HEADERS)
	@mkdir -p $(OUT)
	$(CC) $(CFLAGS) -o $@ $(SOURCES) $(LDLIBS)

.PHONY: clean
clean:
	rm -f $(OUT)/uno-sim-bin

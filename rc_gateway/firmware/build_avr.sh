#!/usr/bin/env bash
# Builds the PPM relay with plain avr-gcc (Debian: apt-get install gcc-avr avr-libc binutils-avr)
# and optionally flashes it with avrdude. Not part of CI.
#   firmware/build_avr.sh                  # -> build/ppm_relay/ppm_relay.hex (repository root)
#   firmware/build_avr.sh /dev/ttyUSB0     # ... and upload through the Pro Mini's bootloader
set -euo pipefail
here="$(cd "$(dirname "$0")/ppm_relay" && pwd)"
out="${BUILD_DIR:-$here/../../../build/ppm_relay}"  # the repository's ignored build/
mkdir -p "$out"
avr-g++ -mmcu=atmega328p -DF_CPU=8000000UL -Os -std=gnu++11 -Wall -Wextra -Wshadow \
  -fno-exceptions -fno-rtti -ffunction-sections -fdata-sections -Wl,--gc-sections \
  -I"$here" "$here/relay_main.cpp" "$here"/src/rc_shared/*.cpp -o "$out/ppm_relay.elf"
avr-objcopy -O ihex -R .eeprom "$out/ppm_relay.elf" "$out/ppm_relay.hex"
avr-size -C --mcu=atmega328p "$out/ppm_relay.elf"
if [[ $# -ge 1 ]]; then
  # The 8 MHz Pro Mini bootloader talks at 57600 baud.
  avrdude -p m328p -c arduino -P "$1" -b 57600 -U flash:w:"$out/ppm_relay.hex":i
fi

#pragma once
// The compiled relay firmware (ppm_relay.elf) running in simavr as an ATmega328P at 8 MHz: bytes
// put on its receive line at chosen times, the levels of its pins with the cycle of each change,
// the bytes it transmits with the cycle of each, and the firmware's diagnostics block read from
// its RAM. Time is simulated: 8 cycles per microsecond from reset, nothing waits on the host.

#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <vector>

namespace wingswarm::rc::testing {

/// One change of a pin's level.
struct PinEdge {
  std::uint64_t cycle;  ///< CPU cycle of the change (8 per us) since reset
  bool level;           ///< the new level
};

/// One byte written to the transmitter (UDR0).
struct TxByte {
  std::uint64_t cycle;  ///< CPU cycle of the write since reset
  std::uint8_t value;
};

/// A change of the firmware's link state (relay_diagnostics.link_state, LinkState's values).
struct StateChange {
  std::uint64_t cycle;  ///< first sample that saw the new state (sampled every kStateSampleCycles)
  std::uint8_t state;
};

/// The pins the relay drives.
enum class RelayPin : std::uint8_t {
  kPpm = 1,          ///< PB1 = OC1A = D9, the PPM output
  kPpmInverted = 2,  ///< PB2 = OC1B = D10, the inverted copy
  kLed = 5,          ///< PB5 = D13, the status LED
};

/// The firmware's relay_diagnostics block (relay_main.cpp), as read from its RAM.
struct RelayDiagnostics {
  std::uint8_t link_state;
  std::uint16_t rx_overflows;    ///< bytes dropped because the receive ring was full
  std::uint16_t rx_line_errors;  ///< framing errors and hardware overruns
};

class EmulatedRelay {
 public:
  static constexpr std::uint32_t kCpuHz = 8000000;  ///< the Pro Mini's clock [Hz]
  static constexpr std::uint64_t kCyclesPerUs = kCpuHz / 1000000;
  static constexpr std::uint64_t kStateSampleCycles = 20 * kCyclesPerUs;  ///< 20 us

  /// Loads the ELF into a fresh ATmega328P at reset. @throws std::runtime_error naming the file
  /// or the missing piece (the ELF unreadable, no relay_diagnostics symbol, no simavr core).
  explicit EmulatedRelay(const std::string& elf_path);
  ~EmulatedRelay();
  EmulatedRelay(const EmulatedRelay&) = delete;
  EmulatedRelay& operator=(const EmulatedRelay&) = delete;

  /// Puts `bytes` on the receive line back to back (one every `byte_us`), the first starting at
  /// start_us [us since reset], which must not be in the past. Returns when the last one ends
  /// [us]. The emulated UART hands a byte to the firmware one character time after its start,
  /// at most one per character time: faster input only fills simavr's 64-byte FIFO, then drops.
  double send(const std::vector<std::uint8_t>& bytes, double start_us, double byte_us = 40.0);
  /// Runs the program until t_us [us since reset]. @throws std::runtime_error if it crashed.
  void run_until(double t_us);

  std::uint64_t cycle() const;
  double now_us() const { return static_cast<double>(cycle()) / kCyclesPerUs; }
  /// The emulated UART's character time [us] as the firmware configured it (40 at 250000 8N1).
  double uart_byte_us() const;
  /// Bytes simavr's UART dropped because its receive FIFO was full (the chip has none of it: all
  /// input must be taken by the firmware's receive interrupt). One relay at a time per process.
  std::uint64_t uart_overruns() const;
  /// The cycle at which the firmware started Timer1's clock (0: not yet). Timer1 ticks every
  /// 8 cycles from there, and every compare-output edge falls on a tick.
  std::uint64_t timer1_start_cycle() const { return timer1_start_cycle_; }

  /// Level changes of a pin since reset (the first entry: its level when first driven).
  const std::vector<PinEdge>& edges(RelayPin pin) const;
  const std::vector<TxByte>& transmitted() const { return tx_; }
  const std::vector<StateChange>& state_changes() const { return states_; }
  RelayDiagnostics diagnostics() const;
  /// Bytes still waiting to be put on the line.
  std::size_t bytes_queued() const { return rx_queue_.size(); }

 private:
  struct Impl;
  struct PinWatch {
    EmulatedRelay* self;
    RelayPin pin;
    std::vector<PinEdge> edges;
  };
  struct QueuedByte {
    std::uint64_t cycle;
    std::uint8_t value;
  };

  void on_pin(PinWatch* watch, std::uint32_t value);
  void schedule_rx();
  std::uint64_t deliver_rx();
  std::uint64_t sample_state();

  std::unique_ptr<Impl> impl_;
  std::vector<std::unique_ptr<PinWatch>> pins_;
  std::deque<QueuedByte> rx_queue_;  ///< not yet on the line, sorted by cycle
  std::vector<TxByte> tx_;
  std::vector<StateChange> states_;
  std::uint64_t timer1_start_cycle_ = 0;
  std::uint16_t diagnostics_address_ = 0;  ///< in the AVR's data space
};

}  // namespace wingswarm::rc::testing

#include "emulated_relay.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

// simavr's headers are C; they carry their own extern "C" blocks.
#include "avr_ioport.h"
#include "avr_uart.h"
#include "sim_avr.h"
#include "sim_cycle_timers.h"
#include "sim_elf.h"
#include "sim_io.h"
#include "sim_irq.h"

namespace wingswarm::rc::testing {

namespace {

// ATmega328P data addresses and bits (avr-libc's iom328p.h).
constexpr avr_io_addr_t kTccr1b = 0x81;          // Timer1 control register B
constexpr std::uint8_t kTimer1ClockBits = 0x07;  // CS12:0
constexpr avr_io_addr_t kUcsr0a = 0xC0;          // U2X0 = bit 1
constexpr avr_io_addr_t kUcsr0b = 0xC1;          // UCSZ02 = bit 2
constexpr avr_io_addr_t kUcsr0c = 0xC2;          // UPM01 = bit 5, USBS0 = bit 3, UCSZ01:00 = 2:1
constexpr avr_io_addr_t kUbrr0l = 0xC4;
constexpr avr_io_addr_t kUbrr0h = 0xC5;
constexpr std::uint32_t kElfDataOffset = 0x800000;  // avr-ld's address of the data space

// CPU cycles per UART character for the frame format in the registers: start bit, data bits,
// parity bit only if enabled, stop bits.
avr_cycle_count_t uart_cycles_per_byte(const std::uint8_t* data) {
  const unsigned ubrr = data[kUbrr0l] | ((data[kUbrr0h] & 0x0FU) << 8);
  const unsigned cycles_per_bit = (ubrr + 1U) * ((data[kUcsr0a] & 0x02U) != 0 ? 8U : 16U);
  static const unsigned kDataBits[8] = {5, 6, 7, 8, 8, 8, 8, 9};
  const unsigned size = ((data[kUcsr0c] >> 1) & 0x03U) | ((data[kUcsr0b] & 0x04U) != 0 ? 4U : 0U);
  const unsigned parity = (data[kUcsr0c] & 0x20U) != 0 ? 1U : 0U;
  const unsigned stop = (data[kUcsr0c] & 0x08U) != 0 ? 2U : 1U;
  return cycles_per_bit * (1U + kDataBits[size] + parity + stop);
}

std::atomic<std::uint64_t> g_uart_overruns{0};

// simavr's messages: errors to stderr, counting its UART's receive overruns; the rest dropped.
void log_errors(avr_t*, const int level, const char* format, va_list ap) {
  if (level > LOG_ERROR) return;
  char text[256];
  std::vsnprintf(text, sizeof(text), format, ap);
  if (std::strstr(text, "RX buffer overrun") != nullptr) {
    ++g_uart_overruns;
    return;
  }
  std::fputs(text, stderr);
}

}  // namespace

struct EmulatedRelay::Impl {
  avr_t* avr = nullptr;
  elf_firmware_t firmware{};
  avr_uart_t* uart = nullptr;
  avr_irq_t* uart_in = nullptr;
  std::uint8_t tccr1b = 0;  // last value written
  std::uint64_t overruns_at_start = 0;

  // simavr's callbacks (a nested class may use the relay's private members).
  static avr_cycle_count_t deliver_rx(avr_t*, avr_cycle_count_t, void* param) {
    return static_cast<EmulatedRelay*>(param)->deliver_rx();
  }
  static avr_cycle_count_t sample_state(avr_t*, avr_cycle_count_t, void* param) {
    return static_cast<EmulatedRelay*>(param)->sample_state();
  }
  static void on_tx(avr_irq_t*, std::uint32_t value, void* param) {
    auto* self = static_cast<EmulatedRelay*>(param);
    self->tx_.push_back({self->cycle(), static_cast<std::uint8_t>(value & 0xFFU)});
  }
  static void on_pin(avr_irq_t*, std::uint32_t value, void* param) {
    auto* watch = static_cast<PinWatch*>(param);
    watch->self->on_pin(watch, value);
  }
  // simavr 1.6 counts a parity bit in every character (11 bits for 8N1: 44 us at 250000 baud,
  // not 40): after each write of the UART's setup, the character time is set from the format.
  static void on_uart_setup(avr_irq_t*, std::uint32_t, void* param) {
    Impl* impl = static_cast<Impl*>(param);
    impl->uart->cycles_per_byte = uart_cycles_per_byte(impl->avr->data);
  }
  static void on_tccr1b(avr_irq_t*, std::uint32_t value, void* param) {
    auto* self = static_cast<EmulatedRelay*>(param);
    const auto v = static_cast<std::uint8_t>(value & 0xFFU);
    if ((self->impl_->tccr1b & kTimer1ClockBits) == 0 && (v & kTimer1ClockBits) != 0) {
      self->timer1_start_cycle_ = self->cycle();
    }
    self->impl_->tccr1b = v;
  }

  ~Impl() {
    if (avr != nullptr) {
      avr_terminate(avr);
      std::free(avr);
    }
    std::free(firmware.flash);
    std::free(firmware.eeprom);
    std::free(firmware.fuse);
    std::free(firmware.lockbits);
    for (std::uint32_t i = 0; i < firmware.symbolcount; ++i) std::free(firmware.symbol[i]);
    std::free(firmware.symbol);
  }
};

EmulatedRelay::EmulatedRelay(const std::string& elf_path) : impl_(std::make_unique<Impl>()) {
  avr_global_logger_set(&log_errors);
  impl_->overruns_at_start = g_uart_overruns;
  if (elf_read_firmware(elf_path.c_str(), &impl_->firmware) != 0) {
    throw std::runtime_error("EmulatedRelay: cannot read the ELF " + elf_path);
  }
  for (std::uint32_t i = 0; i < impl_->firmware.symbolcount; ++i) {
    const avr_symbol_t* s = impl_->firmware.symbol[i];
    if (std::strcmp(s->symbol, "relay_diagnostics") == 0 && s->addr >= kElfDataOffset) {
      diagnostics_address_ = static_cast<std::uint16_t>(s->addr - kElfDataOffset);
    }
  }
  if (diagnostics_address_ == 0) {
    throw std::runtime_error("EmulatedRelay: " + elf_path + " has no relay_diagnostics symbol");
  }
  impl_->avr = avr_make_mcu_by_name("atmega328p");
  if (impl_->avr == nullptr) throw std::runtime_error("EmulatedRelay: simavr has no atmega328p");
  avr_t* avr = impl_->avr;
  avr_init(avr);
  avr->log = LOG_ERROR;
  impl_->firmware.frequency = kCpuHz;  // the ELF carries no simavr section: the Pro Mini's clock
  avr_load_firmware(avr, &impl_->firmware);
  avr->frequency = kCpuHz;

  // The UART: no console printing, no host sleeps while the firmware polls.
  std::uint32_t uart_flags = 0;
  avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &uart_flags);
  impl_->uart_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
  for (avr_io_t* io = avr->io_port; io != nullptr; io = io->next) {
    if (std::strcmp(io->kind, "uart") == 0 && reinterpret_cast<avr_uart_t*>(io)->name == '0') {
      impl_->uart = reinterpret_cast<avr_uart_t*>(io);  // avr_uart_t starts with its avr_io_t
    }
  }
  if (impl_->uart == nullptr || impl_->uart_in == nullptr) {
    throw std::runtime_error("EmulatedRelay: simavr's atmega328p has no UART0");
  }
  for (avr_io_addr_t reg : {kUcsr0a, kUcsr0b, kUcsr0c, kUbrr0l, kUbrr0h}) {
    avr_irq_register_notify(avr_iomem_getirq(avr, reg, nullptr, AVR_IOMEM_IRQ_ALL),
                            &Impl::on_uart_setup, impl_.get());
  }
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
                          &Impl::on_tx, this);

  for (RelayPin pin : {RelayPin::kPpm, RelayPin::kPpmInverted, RelayPin::kLed}) {
    pins_.push_back(std::make_unique<PinWatch>(PinWatch{this, pin, {}}));
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), static_cast<int>(pin)),
                            &Impl::on_pin, pins_.back().get());
  }

  // Writes to TCCR1B: the cycle at which Timer1's clock starts is the origin of its ticks.
  avr_irq_register_notify(avr_iomem_getirq(avr, kTccr1b, nullptr, AVR_IOMEM_IRQ_ALL),
                          &Impl::on_tccr1b, this);

  avr_cycle_timer_register(avr, kStateSampleCycles, &Impl::sample_state, this);
}

EmulatedRelay::~EmulatedRelay() = default;

std::uint64_t EmulatedRelay::cycle() const { return impl_->avr->cycle; }

std::uint64_t EmulatedRelay::uart_overruns() const {
  return g_uart_overruns - impl_->overruns_at_start;
}

double EmulatedRelay::uart_byte_us() const {
  return static_cast<double>(impl_->uart->cycles_per_byte) / kCyclesPerUs;
}

void EmulatedRelay::on_pin(PinWatch* watch, std::uint32_t value) {
  const bool level = (value & 0xFFU) != 0;  // the low byte is the level, above it simavr's flags
  if (watch->edges.empty() || watch->edges.back().level != level) {
    watch->edges.push_back({cycle(), level});
  }
}

const std::vector<PinEdge>& EmulatedRelay::edges(RelayPin pin) const {
  for (const auto& w : pins_) {
    if (w->pin == pin) return w->edges;
  }
  throw std::invalid_argument("EmulatedRelay::edges: pin not watched");
}

double EmulatedRelay::send(const std::vector<std::uint8_t>& bytes, double start_us,
                           double byte_us) {
  const auto start = static_cast<std::uint64_t>(std::llround(start_us * kCyclesPerUs));
  if (start < cycle()) throw std::invalid_argument("EmulatedRelay::send: start in the past");
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    const auto at = start + static_cast<std::uint64_t>(
                                std::llround(static_cast<double>(i) * byte_us * kCyclesPerUs));
    const QueuedByte q{at, bytes[i]};
    rx_queue_.insert(std::upper_bound(rx_queue_.begin(), rx_queue_.end(), q,
                                      [](const QueuedByte& a, const QueuedByte& b) {
                                        return a.cycle < b.cycle;
                                      }),
                     q);
  }
  schedule_rx();
  return start_us + static_cast<double>(bytes.size()) * byte_us;
}

void EmulatedRelay::schedule_rx() {
  avr_cycle_timer_cancel(impl_->avr, &Impl::deliver_rx, this);
  if (rx_queue_.empty()) return;
  const std::uint64_t due = rx_queue_.front().cycle;
  avr_cycle_timer_register(impl_->avr, due > cycle() ? due - cycle() : 0, &Impl::deliver_rx, this);
}

std::uint64_t EmulatedRelay::deliver_rx() {
  while (!rx_queue_.empty() && rx_queue_.front().cycle <= cycle()) {
    avr_raise_irq(impl_->uart_in, rx_queue_.front().value);
    rx_queue_.pop_front();
  }
  return rx_queue_.empty() ? 0 : rx_queue_.front().cycle;
}

std::uint64_t EmulatedRelay::sample_state() {
  const std::uint8_t s = impl_->avr->data[diagnostics_address_];
  if (states_.empty() || states_.back().state != s) states_.push_back({cycle(), s});
  return cycle() + kStateSampleCycles;
}

RelayDiagnostics EmulatedRelay::diagnostics() const {
  const std::uint8_t* d = impl_->avr->data + diagnostics_address_;
  RelayDiagnostics out{};
  out.link_state = d[0];
  out.rx_overflows = static_cast<std::uint16_t>(d[1] | (d[2] << 8));
  out.rx_line_errors = static_cast<std::uint16_t>(d[3] | (d[4] << 8));
  return out;
}

void EmulatedRelay::run_until(double t_us) {
  const auto end = static_cast<std::uint64_t>(std::llround(t_us * kCyclesPerUs));
  avr_t* avr = impl_->avr;
  while (avr->cycle < end) {
    const int state = avr_run(avr);
    if (state == cpu_Done || state == cpu_Crashed) {
      throw std::runtime_error("EmulatedRelay: the firmware stopped (state " +
                               std::to_string(state) + ") at cycle " + std::to_string(avr->cycle));
    }
  }
}

}  // namespace wingswarm::rc::testing

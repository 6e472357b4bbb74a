#pragma once
// Debian's chromium, headless, driven over the DevTools protocol on a pipe
// (--remote-debugging-pipe: JSON messages ended by a NUL byte on fds 3 and 4), so that a test
// opens a page as a person would, waits for what the page says in its DOM, takes a screenshot
// and reads every console error and uncaught exception, without a WebSocket client.

#include <sys/types.h>

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace wingswarm::viewer::testing {

/// A decoded screenshot, RGBA, row-major.
struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgba;
};

class HeadlessChromium {
 public:
  /// Starts chromium with a window of width x height CSS pixels; its output goes to log_file.
  /// @throws std::runtime_error if it cannot start or does not answer.
  HeadlessChromium(int width, int height, const std::string& log_file);
  ~HeadlessChromium();
  HeadlessChromium(const HeadlessChromium&) = delete;
  HeadlessChromium& operator=(const HeadlessChromium&) = delete;

  /// Opens url in a new page and waits for its load event (at most timeout [s]).
  void open(const std::string& url, double timeout = 30.0);
  /// The value of a JavaScript expression in the page. @throws on an exception in it.
  nlohmann::json evaluate(const std::string& expression);
  /// Evaluates `expression` every 100 ms until it is true; false after timeout [s].
  bool wait_for(const std::string& expression, double timeout);
  /// The page as PNG bytes.
  std::string screenshot_png();
  /// Console errors, failed loads and uncaught exceptions of the page so far, one line each.
  const std::vector<std::string>& errors() const { return errors_; }
  /// Every console message (all levels), for a failure's explanation.
  const std::vector<std::string>& console() const { return console_; }

 private:
  nlohmann::json call(const std::string& method, const nlohmann::json& params, bool in_page = true,
                      double timeout = 30.0);
  // Reads one message within timeout [s]; false on timeout. Handles events.
  bool read_message(nlohmann::json* out, double timeout);
  void on_event(const nlohmann::json& m);

  pid_t pid_ = -1;
  int to_browser_ = -1, from_browser_ = -1;
  std::string buffer_;
  int next_id_ = 1;
  std::string session_;
  bool loaded_ = false;
  std::string user_dir_;
  std::vector<std::string> errors_, console_;
};

/// Decodes PNG bytes. @throws std::runtime_error if they are not a PNG.
Image decode_png(const std::string& png);

/// Pixels of the rectangle [x0, x1) x [y0, y1) whose colour differs from `background` (RGB) by
/// more than `tolerance` in some channel.
std::size_t pixels_unlike(const Image& image, int x0, int y0, int x1, int y1,
                          const std::uint8_t background[3], int tolerance);

/// Of those, the ones of a strong colour (largest minus smallest channel above 90): planes,
/// tubes and highlights rather than the grey grid.
std::size_t coloured_pixels(const Image& image, int x0, int y0, int x1, int y1);

}  // namespace wingswarm::viewer::testing

#include "headless_chromium.hpp"

#include <fcntl.h>
#include <png.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <thread>

namespace wingswarm::viewer::testing {

using nlohmann::json;

namespace {

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::string base64_decode(const std::string& in) {
  static const std::string kAlphabet =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  int bits = 0;
  unsigned value = 0;
  for (const char c : in) {
    if (c == '=') break;
    const std::size_t d = kAlphabet.find(c);
    if (d == std::string::npos) continue;
    value = (value << 6) | static_cast<unsigned>(d);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<char>((value >> bits) & 0xFF));
    }
  }
  return out;
}

}  // namespace

HeadlessChromium::HeadlessChromium(int width, int height, const std::string& log_file) {
  int to[2], from[2];
  if (pipe(to) != 0 || pipe(from) != 0) throw std::runtime_error("chromium: pipe failed");
  user_dir_ = (std::filesystem::temp_directory_path() /
               ("wingswarm_chromium_" + std::to_string(getpid()) + "_" +
                std::to_string(static_cast<long long>(now_s() * 1000))))
                  .string();
  std::vector<std::string> args = {
      "chromium", "--headless", "--no-sandbox", "--remote-debugging-pipe",
      // Software WebGL: a test machine has no GPU.
      "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--disable-gpu-sandbox",
      "--window-size=" + std::to_string(width) + "," + std::to_string(height),
      "--user-data-dir=" + user_dir_, "--no-first-run", "--no-default-browser-check",
      "--disable-extensions", "--hide-scrollbars", "--mute-audio",
      "--disable-background-networking", "--disable-component-update", "about:blank"};
  pid_ = fork();
  if (pid_ < 0) throw std::runtime_error("chromium: fork failed");
  if (pid_ == 0) {
    // The protocol's fds: 3 is what the browser reads, 4 what it writes.
    const int in = dup(to[0]), out = dup(from[1]);
    dup2(in, 3);
    dup2(out, 4);
    const int log = ::open(log_file.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (log >= 0) {
      dup2(log, 1);
      dup2(log, 2);
    }
    for (int fd = 5; fd < 1024; ++fd) close(fd);
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    execvp(argv[0], argv.data());
    _exit(127);
  }
  close(to[0]);
  close(from[1]);
  to_browser_ = to[1];
  from_browser_ = from[0];
  // The browser answers once it is up.
  const json version = call("Browser.getVersion", json::object(), false, 60.0);
  if (!version.contains("product")) throw std::runtime_error("chromium: no version answer");
}

HeadlessChromium::~HeadlessChromium() {
  if (pid_ > 0) {
    try {
      json m = {{"id", next_id_++}, {"method", "Browser.close"}, {"params", json::object()}};
      const std::string text = m.dump() + '\0';
      if (write(to_browser_, text.data(), text.size()) < 0) {
        // The browser has gone already: nothing to close.
      }
    } catch (...) {
    }
    const double give_up = now_s() + 5.0;
    int status = 0;
    while (waitpid(pid_, &status, WNOHANG) == 0) {
      if (now_s() > give_up) {
        kill(pid_, SIGKILL);
        waitpid(pid_, &status, 0);
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  }
  if (to_browser_ >= 0) close(to_browser_);
  if (from_browser_ >= 0) close(from_browser_);
  std::error_code ec;
  std::filesystem::remove_all(user_dir_, ec);
}

bool HeadlessChromium::read_message(json* out, double timeout) {
  const double give_up = now_s() + timeout;
  for (;;) {
    const std::size_t end = buffer_.find('\0');
    if (end != std::string::npos) {
      json m = json::parse(buffer_.substr(0, end));
      buffer_.erase(0, end + 1);
      if (m.contains("method")) {
        on_event(m);
        continue;
      }
      *out = std::move(m);
      return true;
    }
    const double left = give_up - now_s();
    if (left <= 0) return false;
    pollfd p{from_browser_, POLLIN, 0};
    if (poll(&p, 1, static_cast<int>(left * 1000) + 1) <= 0) continue;
    char chunk[65536];
    const ssize_t n = read(from_browser_, chunk, sizeof chunk);
    if (n <= 0) {
      throw std::runtime_error(
          "chromium: the browser closed its pipe (not installed? scripts/setup.sh installs "
          "Debian's chromium; crashed? see its log)");
    }
    buffer_.append(chunk, static_cast<std::size_t>(n));
  }
}

json HeadlessChromium::call(const std::string& method, const json& params, bool in_page,
                            double timeout) {
  const int id = next_id_++;
  json m = {{"id", id}, {"method", method}, {"params", params}};
  if (in_page) m["sessionId"] = session_;
  const std::string text = m.dump() + '\0';
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = write(to_browser_, text.data() + done, text.size() - done);
    if (n <= 0) throw std::runtime_error("chromium: cannot write to the browser");
    done += static_cast<std::size_t>(n);
  }
  const double give_up = now_s() + timeout;
  json reply;
  while (read_message(&reply, give_up - now_s())) {
    if (reply.value("id", -1) != id) continue;
    if (reply.contains("error")) {
      throw std::runtime_error("chromium: " + method + ": " + reply["error"].dump());
    }
    return reply["result"];
  }
  throw std::runtime_error("chromium: no answer to " + method);
}

void HeadlessChromium::on_event(const json& m) {
  const std::string method = m["method"];
  const json& p = m.contains("params") ? m["params"] : json::object();
  if (method == "Page.loadEventFired") loaded_ = true;
  if (method == "Runtime.consoleAPICalled") {
    std::string text = p.value("type", std::string("log")) + ":";
    for (const json& a : p["args"]) {
      text += ' ';
      text += a.contains("value") ? a["value"].dump() : a.value("description", std::string("?"));
    }
    console_.push_back(text);
    const std::string type = p.value("type", std::string());
    if (type == "error" || type == "assert") errors_.push_back("console " + text);
  } else if (method == "Runtime.exceptionThrown") {
    const json& d = p["exceptionDetails"];
    // Appended piece by piece: g++ 12 warns falsely (-Wrestrict) on "literal" + string&&.
    std::string text = "Uncaught ";
    text += d.value("text", std::string());
    if (d.contains("exception")) {
      text += ' ';
      text += d["exception"].value("description", std::string());
    }
    text += " at ";
    text += d.value("url", std::string());
    text += ':';
    text += std::to_string(d.value("lineNumber", 0));
    errors_.push_back(text);
    console_.push_back(text);
  } else if (method == "Log.entryAdded") {
    const json& e = p["entry"];
    const std::string text = e.value("level", std::string()) + ": " +
                             e.value("text", std::string()) + " " + e.value("url", std::string());
    console_.push_back(text);
    if (e.value("level", std::string()) == "error") errors_.push_back(text);
  }
}

void HeadlessChromium::open(const std::string& url, double timeout) {
  const json target = call("Target.createTarget", {{"url", "about:blank"}}, false);
  const json attached =
      call("Target.attachToTarget", {{"targetId", target["targetId"]}, {"flatten", true}}, false);
  session_ = attached["sessionId"];
  call("Runtime.enable", json::object());
  call("Log.enable", json::object());
  call("Page.enable", json::object());
  loaded_ = false;
  call("Page.navigate", {{"url", url}});
  const double give_up = now_s() + timeout;
  json ignored;
  while (!loaded_ && now_s() < give_up) read_message(&ignored, 0.1);
  if (!loaded_) throw std::runtime_error("chromium: " + url + " did not load in time");
}

json HeadlessChromium::evaluate(const std::string& expression) {
  const json r = call("Runtime.evaluate", {{"expression", expression}, {"returnByValue", true}});
  if (r.contains("exceptionDetails")) {
    throw std::runtime_error("chromium: " + expression + ": " + r["exceptionDetails"].dump());
  }
  return r["result"].value("value", json());
}

bool HeadlessChromium::wait_for(const std::string& expression, double timeout) {
  const double give_up = now_s() + timeout;
  for (;;) {
    const json v = evaluate("Boolean(" + expression + ")");
    if (v.is_boolean() && v.get<bool>()) return true;
    if (now_s() > give_up) return false;
    // Drain events meanwhile, so that console errors are seen as they happen.
    json ignored;
    read_message(&ignored, 0.1);
  }
}

std::string HeadlessChromium::screenshot_png() {
  const json r = call("Page.captureScreenshot", {{"format", "png"}});
  return base64_decode(r["data"].get<std::string>());
}

Image decode_png(const std::string& png) {
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  if (png_image_begin_read_from_memory(&image, png.data(), png.size()) == 0) {
    throw std::runtime_error(std::string("not a PNG: ") + image.message);
  }
  image.format = PNG_FORMAT_RGBA;
  Image out;
  out.width = static_cast<int>(image.width);
  out.height = static_cast<int>(image.height);
  out.rgba.resize(PNG_IMAGE_SIZE(image));
  if (png_image_finish_read(&image, nullptr, out.rgba.data(), 0, nullptr) == 0) {
    throw std::runtime_error(std::string("bad PNG: ") + image.message);
  }
  return out;
}

std::size_t pixels_unlike(const Image& image, int x0, int y0, int x1, int y1,
                          const std::uint8_t background[3], int tolerance) {
  std::size_t n = 0;
  for (int y = std::max(0, y0); y < std::min(image.height, y1); ++y) {
    for (int x = std::max(0, x0); x < std::min(image.width, x1); ++x) {
      const std::uint8_t* p = &image.rgba[4 * (static_cast<std::size_t>(y) * image.width + x)];
      for (int c = 0; c < 3; ++c) {
        if (std::abs(int{p[c]} - int{background[c]}) > tolerance) {
          ++n;
          break;
        }
      }
    }
  }
  return n;
}

std::size_t coloured_pixels(const Image& image, int x0, int y0, int x1, int y1) {
  std::size_t n = 0;
  for (int y = std::max(0, y0); y < std::min(image.height, y1); ++y) {
    for (int x = std::max(0, x0); x < std::min(image.width, x1); ++x) {
      const std::uint8_t* p = &image.rgba[4 * (static_cast<std::size_t>(y) * image.width + x)];
      const int hi = std::max({int{p[0]}, int{p[1]}, int{p[2]}});
      const int lo = std::min({int{p[0]}, int{p[1]}, int{p[2]}});
      if (hi - lo > 90) ++n;
    }
  }
  return n;
}

}  // namespace wingswarm::viewer::testing

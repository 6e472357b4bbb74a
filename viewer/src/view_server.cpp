#include "wingswarm/viewer/view_server.hpp"

#include <httplib.h>
#include <sys/socket.h>

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace wingswarm::viewer {
namespace fs = std::filesystem;

namespace {

std::string read_whole(const std::string& path, const std::string& what) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error("cannot read " + path + " (" + what + ")");
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

std::string env_or(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  return v != nullptr && *v != '\0' ? std::string(v) : fallback;
}

// A number from a query parameter: the whole text, finite.
bool parse_number(const std::string& text, double* out) {
  if (text.empty()) return false;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size() || !std::isfinite(v)) return false;
  *out = v;
  return true;
}

}  // namespace

ReplayFrames::ReplayFrames(std::shared_ptr<const ReplaySwarm> swarm, double speed, bool paused,
                           double now)
    : swarm_(std::move(swarm)), clock_(swarm_->t_begin(), swarm_->t_end(), speed, paused, now) {}

Frame ReplayFrames::frame(double now) {
  double t = 0.0;
  ReplayPosition position;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    t = clock_.time(now);
    position = clock_.position(now);
  }
  Frame f = swarm_->frame(t);
  f.replay = position;
  return f;
}

std::string ReplayFrames::control(const std::map<std::string, std::string>& params, double now) {
  double speed = 0.0, seek = 0.0;
  bool has_speed = false, has_seek = false, has_play = false, play = false;
  for (const auto& [key, value] : params) {
    if (key == "speed") {
      if (!parse_number(value, &speed) || !(speed > 0.0 && speed <= 100.0)) {
        return "speed must be a number in (0, 100], not '" + value + "'";
      }
      has_speed = true;
    } else if (key == "seek") {
      if (!parse_number(value, &seek)) return "seek must be a time in seconds, not '" + value + "'";
      has_seek = true;
    } else if (key == "play") {
      if (value != "0" && value != "1") return "play must be 0 or 1, not '" + value + "'";
      has_play = true;
      play = value == "1";
    } else {
      return "unknown parameter '" + key + "' (play, speed, seek)";
    }
  }
  std::lock_guard<std::mutex> lock(mutex_);
  if (has_speed) clock_.set_speed(speed, now);
  if (has_seek) clock_.seek(seek, now);
  if (has_play) clock_.set_paused(!play, now);
  return {};
}

LiveFrames::LiveFrames(Scene scene, const LiveSourceSettings& settings)
    : scene_(std::move(scene)), source_(settings) {}

struct ViewServer::Impl {
  FrameSource& source;
  ServerSettings settings;
  httplib::Server http;
  std::map<std::string, std::pair<std::string, std::string>> files;  // path -> (type, content)
  std::thread listener, producer;

  // The mailbox: the newest frame only.
  std::mutex mutex;
  std::condition_variable changed;
  std::uint64_t seq = 0;
  std::shared_ptr<const std::string> event;
  bool stopping = false;

  std::atomic<std::uint64_t> frames_built{0}, frames_sent{0}, streams_opened{0}, streams_refused{0};
  std::atomic<int> streams_open{0};

  Impl(FrameSource& s, ServerSettings st) : source(s), settings(std::move(st)) {}

  void produce() {
    const auto period = std::chrono::duration<double>(1.0 / settings.rate);
    auto next = std::chrono::steady_clock::now();
    std::string previous;
    for (;;) {
      {
        std::unique_lock<std::mutex> lock(mutex);
        if (changed.wait_until(lock, next, [&] { return stopping; })) return;
      }
      next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(period);
      // Catch up after a stall without a burst of frames.
      const auto now_tp = std::chrono::steady_clock::now();
      if (next < now_tp) next = now_tp;
      // Nobody watching: nothing to build (the DDS readers keep the model current).
      if (streams_open.load() == 0) continue;
      std::string json = frame_json(source.frame(steady_seconds()));
      // A paused replay or a quiet swarm: the same frame is not sent again.
      if (json == previous) continue;
      previous = json;
      auto e = std::make_shared<const std::string>("data: " + json + "\n\n");
      {
        std::lock_guard<std::mutex> lock(mutex);
        event = std::move(e);
        ++seq;
      }
      ++frames_built;
      changed.notify_all();
    }
  }

  // Waits for a frame newer than *last (at most 1 s); null on timeout, or when stopping.
  std::shared_ptr<const std::string> wait_newer(std::uint64_t* last, bool* stop) {
    std::unique_lock<std::mutex> lock(mutex);
    changed.wait_for(lock, std::chrono::seconds(1), [&] { return stopping || seq > *last; });
    *stop = stopping;
    if (stopping || seq <= *last) return nullptr;
    *last = seq;
    return event;
  }

  void routes() {
    http.Get("/", [this](const httplib::Request&, httplib::Response& res) {
      serve("/index.html", res);
    });
    for (const auto& [path, file] : files) {
      http.Get(path, [this, p = path](const httplib::Request&, httplib::Response& res) {
        serve(p, res);
      });
    }
    http.Get("/api/scene", [this](const httplib::Request&, httplib::Response& res) {
      res.set_content(scene_json(source.scene()), "application/json");
    });
    http.Get("/api/frame", [this](const httplib::Request&, httplib::Response& res) {
      res.set_content(frame_json(source.frame(steady_seconds())), "application/json");
    });
    http.Get("/api/stats", [this](const httplib::Request&, httplib::Response& res) {
      std::ostringstream s;
      s << "{\"frames_built\":" << frames_built << ",\"frames_sent\":" << frames_sent
        << ",\"streams_opened\":" << streams_opened << ",\"streams_open\":" << streams_open
        << ",\"streams_refused\":" << streams_refused << "}";
      res.set_content(s.str(), "application/json");
    });
    http.Post("/api/replay", [this](const httplib::Request& req, httplib::Response& res) {
      std::map<std::string, std::string> params;
      for (const auto& [k, v] : req.params) {
        if (params.count(k) != 0) {
          res.status = 400;
          res.set_content("parameter '" + k + "' given twice\n", "text/plain");
          return;
        }
        params[k] = v;
      }
      const std::string error = source.control(params, steady_seconds());
      if (!error.empty()) {
        res.status = 400;
        res.set_content(error + "\n", "text/plain");
        return;
      }
      res.set_content("{\"ok\":true}", "application/json");
    });
    http.Get("/api/stream", [this](const httplib::Request&, httplib::Response& res) {
      if (streams_open.fetch_add(1) >= settings.max_streams) {
        streams_open.fetch_sub(1);
        ++streams_refused;
        res.status = 503;
        res.set_content(
            "too many event streams open (at most " + std::to_string(settings.max_streams) + ")\n",
            "text/plain");
        return;
      }
      ++streams_opened;
      res.set_header("Cache-Control", "no-cache");
      auto last = std::make_shared<std::uint64_t>(0);
      res.set_chunked_content_provider(
          "text/event-stream",
          [this, last](std::size_t, httplib::DataSink& sink) {
            bool stop = false;
            const std::shared_ptr<const std::string> e = wait_newer(last.get(), &stop);
            if (stop) return false;
            if (e == nullptr) {
              // A comment line keeps proxies and the browser from timing the stream out, and
              // finds a client that has gone.
              static const std::string kKeepAlive = ": keep-alive\n\n";
              return sink.write(kKeepAlive.data(), kKeepAlive.size());
            }
            if (!sink.write(e->data(), e->size())) return false;
            ++frames_sent;
            return true;
          },
          [this](bool) { streams_open.fetch_sub(1); });
    });
    http.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
      if (res.body.empty()) {
        res.set_content("wingswarm-view: " + std::to_string(res.status) + " for " + req.method +
                            " " + req.path + "\n",
                        "text/plain");
      }
    });
    http.set_exception_handler(
        [](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
          res.status = 500;
          try {
            std::rethrow_exception(ep);
          } catch (const std::exception& e) {
            res.set_content(std::string("wingswarm-view: ") + e.what() + "\n", "text/plain");
          } catch (...) {
            res.set_content("wingswarm-view: unknown error\n", "text/plain");
          }
        });
  }

  void serve(const std::string& path, httplib::Response& res) {
    const auto& [type, content] = files.at(path);
    res.set_content(content, type.c_str());
  }
};

ViewServer::ViewServer(FrameSource& source, ServerSettings settings) {
  if (!(settings.rate > 0.0 && settings.rate <= 30.0)) {
    throw std::invalid_argument("--rate must be in (0, 30] frames per second");
  }
  if (settings.max_streams < 1) throw std::invalid_argument("max streams < 1");
  if (settings.web_dir.empty())
    settings.web_dir = env_or("WINGSWARM_VIEWER_WEB_DIR", WINGSWARM_VIEWER_WEB_DIR);
  if (settings.three_dir.empty())
    settings.three_dir = env_or("WINGSWARM_THREE_DIR", WINGSWARM_THREE_DIR);
  impl_ = std::make_unique<Impl>(source, settings);
  Impl& m = *impl_;
  // Everything served is read once here: no request touches the file system.
  const fs::path web(settings.web_dir), three(settings.three_dir);
  m.files["/index.html"] = {"text/html; charset=utf-8",
                            read_whole((web / "index.html").string(), "the page")};
  m.files["/viewer.js"] = {"text/javascript",
                           read_whole((web / "viewer.js").string(), "the page's script")};
  m.files["/viewer.css"] = {"text/css",
                            read_whole((web / "viewer.css").string(), "the page's style")};
  m.files["/three/three.min.js"] = {"text/javascript",
                                    read_whole((three / "build" / "three.min.js").string(),
                                               "three.js: install Debian's libjs-three")};
  m.files["/three/OrbitControls.js"] = {
      "text/javascript",
      read_whole((three / "examples" / "js" / "controls" / "OrbitControls.js").string(),
                 "three.js's OrbitControls: install Debian's libjs-three")};

  const int threads = settings.max_streams + 4;  // the streams, and the page's other requests
  m.http.new_task_queue = [threads] {
    return new httplib::ThreadPool(static_cast<size_t>(threads));
  };
  const auto secs = [](double s) { return static_cast<time_t>(s); };
  const auto usecs = [](double s) { return static_cast<time_t>((s - std::floor(s)) * 1e6); };
  m.http.set_read_timeout(secs(settings.read_timeout), usecs(settings.read_timeout));
  m.http.set_write_timeout(secs(settings.write_timeout), usecs(settings.write_timeout));
  m.http.set_keep_alive_timeout(2);
  m.http.set_payload_max_length(64 * 1024);
  m.http.set_socket_options([](socket_t sock) {
    int yes = 1;
    setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    // Accepted sockets inherit this: a client that stops reading fills 64 kB, not megabytes,
    // before the write timeout drops it.
    int buffer = 64 * 1024;
    setsockopt(sock, SOL_SOCKET, SO_SNDBUF, &buffer, sizeof buffer);
  });
  m.routes();
  if (settings.port == 0) {
    port_ = m.http.bind_to_any_port(settings.host);
    if (port_ < 0) throw std::runtime_error("cannot listen on " + settings.host);
  } else {
    if (!m.http.bind_to_port(settings.host, settings.port)) {
      throw std::runtime_error("cannot listen on " + settings.host + ":" +
                               std::to_string(settings.port) + " (in use? try --port)");
    }
    port_ = settings.port;
  }
  m.producer = std::thread([&m] { m.produce(); });
  m.listener = std::thread([&m] { m.http.listen_after_bind(); });
}

ViewServer::~ViewServer() { stop(); }

void ViewServer::stop() {
  if (!impl_) return;
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->stopping = true;
  }
  impl_->changed.notify_all();
  impl_->http.stop();
  if (impl_->listener.joinable()) impl_->listener.join();
  if (impl_->producer.joinable()) impl_->producer.join();
  impl_.reset();
}

std::string ViewServer::url() const {
  const std::string host = impl_ ? impl_->settings.host : std::string("127.0.0.1");
  return "http://" + (host == "0.0.0.0" ? std::string("127.0.0.1") : host) + ":" +
         std::to_string(port_) + "/";
}

ServerStats ViewServer::stats() const {
  ServerStats s;
  if (!impl_) return s;
  s.frames_built = impl_->frames_built;
  s.frames_sent = impl_->frames_sent;
  s.streams_opened = impl_->streams_opened;
  s.streams_open = impl_->streams_open;
  s.streams_refused = impl_->streams_refused;
  return s;
}

}  // namespace wingswarm::viewer

#pragma once
// The viewer's HTTP server on localhost: the page, three.js from Debian's libjs-three, the scene,
// and the frames as server-sent events. One thread builds a frame at most `rate` times a second
// into a mailbox that holds only the newest; each open stream sends the newest frame it has not
// sent, so a client that reads slowly gets fewer frames (never a growing queue), and one that
// stops reading is dropped after the write timeout.

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "wingswarm/viewer/live_source.hpp"
#include "wingswarm/viewer/replay.hpp"
#include "wingswarm/viewer/swarm_view.hpp"

namespace wingswarm::viewer {

/// What the server shows.
class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual Scene scene() const = 0;
  /// The frame at steady time `now` [s]; called from the server's frame thread.
  virtual Frame frame(double now) = 0;
  /// Replay controls from the query parameters play (0|1), speed, seek [s]; returns an error
  /// message (empty: done). Thread-safe.
  virtual std::string control(const std::map<std::string, std::string>& params, double now) = 0;
};

/// A run folder played by a ReplayClock.
class ReplayFrames : public FrameSource {
 public:
  ReplayFrames(std::shared_ptr<const ReplaySwarm> swarm, double speed, bool paused, double now);
  Scene scene() const override { return swarm_->scene(); }
  Frame frame(double now) override;
  std::string control(const std::map<std::string, std::string>& params, double now) override;

 private:
  std::shared_ptr<const ReplaySwarm> swarm_;
  std::mutex mutex_;
  ReplayClock clock_;
};

/// The swarm on DDS.
class LiveFrames : public FrameSource {
 public:
  LiveFrames(Scene scene, const LiveSourceSettings& settings);
  Scene scene() const override { return scene_; }
  Frame frame(double now) override { return source_.frame(now); }
  std::string control(const std::map<std::string, std::string>&, double) override {
    return "a live view has no replay controls";
  }
  const LiveSource& source() const { return source_; }

 private:
  Scene scene_;
  LiveSource source_;
};

struct ServerSettings {
  std::string host = "127.0.0.1";  ///< address to listen on (localhost: the view is not public)
  int port = 8080;                 ///< TCP port; 0: any free port
  double rate = 30.0;              ///< frames per second at most, (0, 30]
  int max_streams = 8;             ///< event streams open at once; more get 503
  double write_timeout = 2.0;      ///< a client that takes no data for this long is dropped [s]
  double read_timeout = 2.0;       ///< a request not received within this is dropped [s]
  std::string web_dir;             ///< the page's files; empty: the source tree's viewer/web
  std::string three_dir;           ///< libjs-three's folder; empty: /usr/share/javascript/three
};

/// Counters of the server, for tests and the status line.
struct ServerStats {
  std::uint64_t frames_built = 0;  ///< frames put in the mailbox
  std::uint64_t frames_sent = 0;   ///< events written to streams
  std::uint64_t streams_opened = 0;
  int streams_open = 0;
  std::uint64_t streams_refused = 0;  ///< over max_streams
};

class ViewServer {
 public:
  /// Loads the page's files and binds the port. @throws std::runtime_error naming the missing
  /// file or the address that cannot be bound; std::invalid_argument for bad settings.
  ViewServer(FrameSource& source, ServerSettings settings);
  /// Stops serving and ends every stream.
  ~ViewServer();
  ViewServer(const ViewServer&) = delete;
  ViewServer& operator=(const ViewServer&) = delete;

  int port() const { return port_; }
  std::string url() const;
  ServerStats stats() const;
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int port_ = 0;
};

}  // namespace wingswarm::viewer

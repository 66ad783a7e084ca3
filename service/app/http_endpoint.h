// The service's HTTP endpoint, served by cpp-httplib on a thread this object owns:
//   GET /healthz  liveness, cheap: 200 "ok" while the process serves, 503 once it shuts down or a
//                 worker thread stopped (restarting the process is then the remedy);
//   GET /readyz   readiness: 200 "ready" or 503 with the reason (no DDS peer, a dead worker, full
//                 queues, shutting down), from the `ready` callback;
//   GET /metrics  Prometheus text.
// The port is exclusive: SO_REUSEADDR (a restart may bind while old connections linger) but not
// httplib's default SO_REUSEPORT, with which a second instance bound the same port and /metrics
// answered from either. Construction binds (throws std::runtime_error naming the address when it
// cannot) and starts serving; destruction stops the server and joins its thread.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <utility>

namespace goniobias::service {

class HttpEndpoint {
 public:
  // The callbacks run on the HTTP thread and must stay valid for the object's lifetime.
  // ready() returns {true, ""} or {false, reason}.
  using Readiness = std::pair<bool, std::string>;
  HttpEndpoint(const std::string& address, int port, std::function<bool()> healthy,
               std::function<Readiness()> ready, std::function<std::string()> metrics_text);
  ~HttpEndpoint();
  HttpEndpoint(const HttpEndpoint&) = delete;
  HttpEndpoint& operator=(const HttpEndpoint&) = delete;

 private:
  struct Impl;  // keeps <httplib.h> (and its `_res` macro from <resolv.h>) out of this header
  std::unique_ptr<Impl> impl_;
};

}  // namespace goniobias::service

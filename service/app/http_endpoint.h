// The service's HTTP endpoint: GET /healthz (200 "ok" while healthy, else 503 "shutting down")
// and GET /metrics (Prometheus text), served by cpp-httplib on a thread this object owns.
// Construction binds (throws std::runtime_error when it cannot) and starts serving; destruction
// stops the server and joins its thread.
#pragma once

#include <functional>
#include <memory>
#include <string>

namespace goniobias::service {

class HttpEndpoint {
 public:
  // The callbacks run on the HTTP thread and must stay valid for the object's lifetime.
  HttpEndpoint(const std::string& address, int port, std::function<bool()> healthy,
               std::function<std::string()> metrics_text);
  ~HttpEndpoint();
  HttpEndpoint(const HttpEndpoint&) = delete;
  HttpEndpoint& operator=(const HttpEndpoint&) = delete;

 private:
  struct Impl;  // keeps <httplib.h> (and its `_res` macro from <resolv.h>) out of this header
  std::unique_ptr<Impl> impl_;
};

}  // namespace goniobias::service

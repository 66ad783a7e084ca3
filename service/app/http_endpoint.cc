// HTTP /healthz and /metrics (see http_endpoint.h).
#include "app/http_endpoint.h"

#include <spdlog/spdlog.h>

#include <atomic>
#include <stdexcept>
#include <thread>
// Last: httplib pulls in <resolv.h>, whose `_res` macro breaks headers included after it.
#include <httplib.h>

namespace goniobias::service {

struct HttpEndpoint::Impl {
  httplib::Server server;
  std::atomic<bool> listen_returned{false};
  std::jthread thread;  // declared after the server: joined before the server is destroyed
};

HttpEndpoint::HttpEndpoint(const std::string& address, int port, std::function<bool()> healthy,
                           std::function<Readiness()> ready,
                           std::function<std::string()> metrics_text)
    : impl_(std::make_unique<Impl>()) {
  httplib::Server& s = impl_->server;
  s.set_socket_options([](socket_t sock) {
    int yes = 1;
    (void)setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof(yes));
  });
  s.Get("/readyz", [ready = std::move(ready)](const httplib::Request&, httplib::Response& res) {
    const auto [ok, reason] = ready();
    res.status = ok ? 200 : 503;
    res.set_content(ok ? std::string("ready\n") : "not ready: " + reason + "\n", "text/plain");
  });
  s.Get("/healthz",
        [healthy = std::move(healthy)](const httplib::Request&, httplib::Response& res) {
          const bool ok = healthy();
          res.status = ok ? 200 : 503;
          // The reason is on /readyz: liveness stays one cheap bit.
          res.set_content(ok ? "ok\n" : "not live: shutting down or a worker stopped (/readyz)\n",
                          "text/plain");
        });
  s.Get("/metrics",
        [metrics_text = std::move(metrics_text)](const httplib::Request&, httplib::Response& res) {
          res.set_content(metrics_text(), "text/plain; version=0.0.4");
        });
  if (!s.bind_to_port(address, port)) {
    throw std::runtime_error("http: cannot bind " + address + ":" + std::to_string(port) +
                             " (in use by another process, or not an address of this host)");
  }
  impl_->thread = std::jthread([d = impl_.get()] {
    d->server.listen_after_bind();
    d->listen_returned.store(true, std::memory_order_release);
  });
  spdlog::info("serve: http on {}:{} (/healthz, /readyz, /metrics)", address, port);
}

HttpEndpoint::~HttpEndpoint() {
  Impl& d = *impl_;
  // stop() is a no-op until the server runs: a stop issued before the thread entered its accept
  // loop would leave it listening for ever and the join below hanging.
  while (!d.server.is_running() && !d.listen_returned.load(std::memory_order_acquire)) {
    std::this_thread::yield();
  }
  d.server.stop();  // listen_after_bind returns; the jthread then joins
}

}  // namespace goniobias::service

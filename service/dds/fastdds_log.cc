// Fast DDS -> spdlog (see fastdds_log.h).
#include "dds/fastdds_log.h"

#include <spdlog/spdlog.h>

#include <fastdds/dds/log/Log.hpp>
#include <memory>
#include <mutex>

namespace goniobias::service {

namespace {

namespace fdds = eprosima::fastdds::dds;

class SpdlogConsumer : public fdds::LogConsumer {
 public:
  void Consume(const fdds::Log::Entry& e) override {
    const char* cat = e.context.category != nullptr ? e.context.category : "";
    switch (e.kind) {
      case fdds::Log::Kind::Error:
        spdlog::error("[fastdds {}] {}", cat, e.message);
        break;
      case fdds::Log::Kind::Warning:
        spdlog::warn("[fastdds {}] {}", cat, e.message);
        break;
      default:
        spdlog::info("[fastdds {}] {}", cat, e.message);
        break;
    }
  }
};

}  // namespace

FastDdsLogToSpdlog::FastDdsLogToSpdlog(const std::string& level) {
  static std::once_flag once;
  std::call_once(once, [] {
    fdds::Log::ClearConsumers();
    fdds::Log::RegisterConsumer(std::make_unique<SpdlogConsumer>());
  });
  fdds::Log::SetVerbosity(level == "info"      ? fdds::Log::Kind::Info
                          : level == "warning" ? fdds::Log::Kind::Warning
                                               : fdds::Log::Kind::Error);
}

FastDdsLogToSpdlog::~FastDdsLogToSpdlog() {
  fdds::Log::Flush();
  fdds::Log::KillThread();
}

}  // namespace goniobias::service

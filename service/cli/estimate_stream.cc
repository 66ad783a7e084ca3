#include "cli/estimate_stream.h"

#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <exception>
#include <limits>
#include <memory>
#include <mutex>
#include <thread>
#include <unordered_map>

#include "cli/channel_stream.h"
#include "cli/corrected_writer.h"
#include "io/csv_reader.h"

namespace goniobias::cli {

using io::CsvRow;
using io::CsvRowReader;
using io::ReadError;

namespace {

// Rows handed from the parser to a worker at a time: the lock is taken once per block, not per
// row (a block is ~0.5 MB; a few per worker in flight bound the memory between the threads).
constexpr std::size_t kBlockRows = 8192;
constexpr std::size_t kBlocksInFlight = 4;

struct Item {
  std::uint32_t channel = 0;  // index in order of first appearance
  std::size_t line = 0;
  core::Sample sample;  // as read
};

struct Block {
  std::vector<std::pair<std::uint32_t, std::string>> new_channels;  // before its rows
  std::vector<Item> items;
};

// A bounded blocking queue of blocks, one producer and one consumer. A mutex and a condition
// variable suffice: they are taken once per kBlockRows rows, and both sides park when idle.
class BlockQueue {
 public:
  void Push(std::unique_ptr<Block> block) {
    std::unique_lock lock(mutex_);
    not_full_.wait(lock, [&] { return blocks_.size() < kBlocksInFlight; });
    blocks_.push_back(std::move(block));
    not_empty_.notify_one();
  }
  // nullptr once closed and drained.
  std::unique_ptr<Block> Pop() {
    std::unique_lock lock(mutex_);
    not_empty_.wait(lock, [&] { return !blocks_.empty() || closed_; });
    if (blocks_.empty()) return nullptr;
    std::unique_ptr<Block> b = std::move(blocks_.front());
    blocks_.pop_front();
    not_full_.notify_one();
    return b;
  }
  void Close() {
    std::lock_guard lock(mutex_);
    closed_ = true;
    not_empty_.notify_all();
  }

 private:
  std::mutex mutex_;
  std::condition_variable not_full_, not_empty_;
  std::deque<std::unique_ptr<Block>> blocks_;
  bool closed_ = false;
};

// The channels one worker owns (index % workers == its number), in order of first appearance.
struct Shard {
  std::vector<std::unique_ptr<ChannelStream>> streams;
  void Take(const Block& block, const EstimateSettings& settings, std::uint32_t workers) {
    for (const auto& [channel, id] : block.new_channels) {
      (void)channel;
      streams.push_back(std::make_unique<ChannelStream>(id, settings, /*keep_samples=*/false));
    }
    for (const Item& item : block.items) {
      streams[item.channel / workers]->Add(item.sample, item.line);
    }
  }
};

// t_ns as seconds with every nanosecond (a double would round an epoch to ~0.2 us).
std::string Seconds(std::int64_t t_ns) {
  char buf[48];  // sign, 19 + 9 digits, point, NUL: room for any int64 (no truncation)
  const std::lldiv_t d = std::lldiv(t_ns, 1'000'000'000LL);
  const bool neg = t_ns < 0;
  std::snprintf(buf, sizeof buf, "%s%lld.%09lld", neg ? "-" : "", std::llabs(d.quot),
                std::llabs(d.rem));
  return buf;
}

std::string OutOfOrderNote(const std::string& channel, std::size_t line, std::int64_t t_ns,
                           std::int64_t previous_ns) {
  return "line " + std::to_string(line) + ": t_s " + Seconds(t_ns) + " of channel '" + channel +
         "' is before its previous row's " + Seconds(previous_ns);
}

}  // namespace

StreamOutcome StreamEstimateCsv(std::istream& in, const EstimateSettings& settings, int threads,
                                StreamedEstimate* out, ReadError* error, std::string* note) {
  const std::uint32_t workers = threads <= 1 ? 1 : static_cast<std::uint32_t>(threads);
  std::vector<Shard> shards(workers);
  std::vector<BlockQueue> queues(threads <= 1 ? 0 : workers);
  std::vector<std::exception_ptr> failures(workers);
  std::vector<std::thread> pool;
  for (std::uint32_t w = 0; w < queues.size(); ++w) {
    pool.emplace_back([&, w] {
      try {
        while (std::unique_ptr<Block> b = queues[w].Pop()) shards[w].Take(*b, settings, workers);
        for (auto& s : shards[w].streams) s->Finish();
      } catch (...) {
        failures[w] = std::current_exception();
        while (queues[w].Pop()) {  // keep the parser from blocking on a full queue
        }
      }
    });
  }
  std::vector<std::unique_ptr<Block>> pending(workers);
  auto flush = [&](std::uint32_t w) {
    if (pending[w] == nullptr) return;
    if (queues.empty()) {
      shards[w].Take(*pending[w], settings, workers);
      pending[w]->new_channels.clear();
      pending[w]->items.clear();
      return;
    }
    queues[w].Push(std::move(pending[w]));
  };
  auto block_of = [&](std::uint32_t w) -> Block& {
    if (pending[w] == nullptr) {
      pending[w] = std::make_unique<Block>();
      pending[w]->items.reserve(kBlockRows);
    }
    return *pending[w];
  };

  CsvRowReader reader(in);
  CsvRow row;
  std::unordered_map<std::string, std::uint32_t> index;
  std::vector<std::int64_t> last_t_ns;
  std::vector<std::string> ids;
  StreamOutcome outcome = StreamOutcome::kDone;
  while (reader.Next(&row)) {
    auto [it, inserted] = index.try_emplace(row.channel_id, static_cast<std::uint32_t>(ids.size()));
    const std::uint32_t c = it->second;
    const std::uint32_t w = c % workers;
    if (inserted) {
      ids.push_back(row.channel_id);
      last_t_ns.push_back(std::numeric_limits<std::int64_t>::min());
      block_of(w).new_channels.emplace_back(c, row.channel_id);
    } else if (row.sample.t_ns < last_t_ns[c]) {
      *note = OutOfOrderNote(row.channel_id, row.line, row.sample.t_ns, last_t_ns[c]);
      outcome = StreamOutcome::kOutOfOrder;
      break;
    }
    last_t_ns[c] = row.sample.t_ns;
    Block& b = block_of(w);
    b.items.push_back({c, row.line, row.sample});
    if (b.items.size() >= kBlockRows) flush(w);
  }
  if (reader.failed()) {
    *error = reader.error();
    outcome = StreamOutcome::kMalformed;
  }
  if (outcome == StreamOutcome::kDone) {
    for (std::uint32_t w = 0; w < workers; ++w) flush(w);
  }
  for (BlockQueue& q : queues) q.Close();
  for (std::thread& t : pool) t.join();
  for (const std::exception_ptr& f : failures) {
    if (f) std::rethrow_exception(f);
  }
  if (outcome != StreamOutcome::kDone) return outcome;
  if (queues.empty()) {
    for (auto& s : shards[0].streams) s->Finish();
  }
  std::vector<const ChannelStream*> streams;
  streams.reserve(ids.size());
  for (std::size_t c = 0; c < ids.size(); ++c) {
    streams.push_back(shards[c % workers].streams[c / workers].get());
  }
  out->report = ReportChannels(streams, settings, "csv", {});
  out->ignored_columns = reader.ignored_columns();
  for (const ChannelStream* s : streams) {
    out->channel_estimates.emplace(s->channel_id(), s->summary().estimate);
  }
  return StreamOutcome::kDone;
}

bool WriteCorrectedFromCsv(std::istream& in, const nlohmann::json& report,
                           const std::map<std::string, core::BiasEstimate>& channel_estimates,
                           const EstimateSettings& settings, std::ostream& out) {
  CorrectedCsvWriter writer(report, channel_estimates, settings, out);
  CsvRowReader reader(in);
  CsvRow row;
  while (reader.Next(&row)) writer.Write(row.channel_id, row.sample);
  return !reader.failed();
}

}  // namespace goniobias::cli

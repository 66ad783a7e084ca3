#include "pipeline/channel_pipeline.h"

namespace goniobias::service {
namespace {

RejectReason FromCore(core::ErrorCode code) {
  switch (code) {
    case core::ErrorCode::kNonFinite:
      return RejectReason::kNonFinite;
    case core::ErrorCode::kBetaOutOfRange:
      return RejectReason::kBetaOutOfRange;
    case core::ErrorCode::kInvalidSigma:
      return RejectReason::kInvalidSigma;
    case core::ErrorCode::kTimeBackwards:
      return RejectReason::kTimeBackwards;
    case core::ErrorCode::kSigmaOutOfBounds:
      return RejectReason::kSigmaOutOfBounds;
    case core::ErrorCode::kAlphaOutOfRange:
      return RejectReason::kAlphaOutOfRange;
    case core::ErrorCode::kTimeOutOfRange:
      return RejectReason::kTimeOutOfRange;
    default:
      return RejectReason::kOther;
  }
}

}  // namespace

// A closed pass goes to the sink, into its sensor's combiner, and the sensor's new estimate to
// the sink; a station sensor's recorded samples follow (joint tracks), off the per-sample path.
class ChannelPipeline::PassPublisher final : public ClosedPassSink {
 public:
  PassPublisher(const ChannelPipeline& channel, PipelineOutput& out)
      : channel_(channel), out_(out) {}
  void OnClosedPass(const core::PassEstimate& pass, std::span<const core::Sample> samples,
                    bool truncated) override {
    if (out_.passes != nullptr) Bump(*out_.passes);
    EstimateSink* sink = out_.sink;
    if (sink != nullptr) sink->OnPass(channel_.channel_id_, channel_.sensor_id_, out_.worker, pass);
    const core::SensorEstimate estimate = channel_.sensor_->Add(pass);
    if (out_.sensor_estimates != nullptr) Bump(*out_.sensor_estimates);
    if (sink == nullptr) return;
    sink->OnSensor(channel_.sensor_id_, out_.worker, estimate, channel_.sensor_->seq());
    if (channel_.record_samples_)
      sink->OnPassSamples(channel_.channel_id_, channel_.sensor_id_, pass, samples, truncated);
  }

 private:
  const ChannelPipeline& channel_;
  PipelineOutput& out_;
};

ChannelPipeline::ChannelPipeline(std::string_view channel_id, const core::ChannelConfig& channel,
                                 const SeqRules& seq, std::uint32_t cadence_offset)
    : channel_id_(channel_id), seq_rules_(seq), estimator_(channel) {
  estimator_.StaggerCadence(cadence_offset);
}

void ChannelPipeline::StartPasses(const PassRules& rules, SensorPipeline* sensor,
                                  std::string_view sensor_id, int next_pass_index) {
  passes_.emplace(rules, next_pass_index);
  record_samples_ = rules.record_samples;
  sensor_ = sensor;
  sensor_id_ = sensor_id;
}

void ChannelPipeline::Refuse(ChannelCounters& cc, RejectReason r) {
  Bump(cc.rejected[static_cast<std::size_t>(r)]);
}

void ChannelPipeline::RestartTimeline(std::uint64_t seq, ChannelCounters& cc, PipelineOutput& out) {
  if (passes_) {
    PassPublisher publish(*this, out);
    passes_->Restart(&out.finished, publish);
  }
  estimator_.Restart();
  seq_.StartTimeline(seq, cc);
}

std::optional<core::Sample> ChannelPipeline::Add(const InputSample& in, std::int64_t now_ns,
                                                 ChannelCounters& cc, PipelineOutput& out) {
  const std::uint64_t seq = in.seq;
  const std::int64_t t_ns = in.sample.t_ns;
  // seq 0: the publisher does not number its samples: no duplicate or gap logic then.
  const SeqClass seq_class = seq != 0 ? seq_.Classify(seq, cc) : SeqClass::kNew;
  // After the seq is marked received (it is no gap), before the seq logic acts on it: a run of
  // such stamps under old seqs would otherwise count as the evidence of a new timeline and
  // restart the window for samples the estimator then refuses.
  if (!core::CheckTime(t_ns)) {
    Refuse(cc, RejectReason::kTimeOutOfRange);
    return std::nullopt;
  }
  bool new_seq_run = false;  // an old seq accepted: its successors are new, not duplicates
  if (seq != 0) {
    switch (seq_class) {
      case SeqClass::kNew:
        seq_.EndRefill();
        break;
      case SeqClass::kDuplicate:  // received before: a true duplicate, never a new timeline
        Refuse(cc, RejectReason::kDuplicateSeq);
        return std::nullopt;
      case SeqClass::kLate:  // counted as a gap when it was skipped; it arrived after all
        if (t_ns < estimator_.last_t_ns()) {
          Refuse(cc, RejectReason::kOutOfOrder);
          return std::nullopt;
        }
        break;
      case SeqClass::kOld:
        // Further back than the seen-window remembers. A restarted publisher starts over in
        // both seq and time: a run of such samples is a new timeline, not duplicates. Judged
        // against the last accepted seq, as far back as that goes: a refused sample with an
        // absurd seq must not make its successors duplicates.
        if (seq_.has_seq() && seq <= seq_.last_seq() && t_ns <= estimator_.last_t_ns()) {
          if (seq_.TakeAsRefill(seq, t_ns, seq_rules_)) {
            Refuse(cc, RejectReason::kDuplicateSeq);
            return std::nullopt;
          }
          if (t_ns < estimator_.last_t_ns() && seq_.NewTimeline(t_ns, seq_rules_)) {
            RestartTimeline(seq, cc, out);
          } else {
            Refuse(cc, RejectReason::kDuplicateSeq);
            return std::nullopt;
          }
        } else {
          new_seq_run = true;
        }
        break;
    }
  }
  core::Result<core::Sample> added = estimator_.Add(in.sample);
  if (!added && added.error().code == core::ErrorCode::kTimeBackwards &&
      seq_.NewTimeline(t_ns, seq_rules_)) {
    RestartTimeline(seq, cc, out);
    added = estimator_.Add(in.sample);
  }
  if (!added) {
    Refuse(cc, FromCore(added.error().code));
    return std::nullopt;
  }
  seq_.Accept(seq, new_seq_run);
  dirty_ = true;
  Bump(cc.accepted);
  cc.last_sample_t_ns.store(t_ns, std::memory_order_relaxed);
  if (passes_) {
    last_accept_ns_ = now_ns;
    PassPublisher publish(*this, out);
    passes_->Add(*added, &out.finished, publish);
  }
  return *added;
}

CorrectedSample ChannelPipeline::Correct(const InputSample& in,
                                         const core::Sample& resolved) const {
  CorrectedSample out;
  out.seq = in.seq;
  out.sample = in.sample;  // as received, with the sigmas the estimator took
  out.sample.sigma_beta_rad = resolved.sigma_beta_rad;
  out.sample.sigma_alpha_rad = resolved.sigma_alpha_rad;
  out.applied = core::ChooseCorrection(
      sensor_ != nullptr ? sensor_->correction() : core::CorrectionEstimate{}, channel_correction_);
  out.corrected =
      core::ApplyCorrection(out.sample.beta_rad, out.sample.sigma_beta_rad, out.applied);
  return out;
}

void ChannelPipeline::Estimate(std::vector<core::Sample>& scratch, std::int64_t now_ns,
                               bool final_estimate, ChannelCounters& cc, PipelineOutput& out) {
  const core::BiasEstimate e = estimator_.Estimate(scratch);
  dirty_ = false;
  last_estimate_ns_ = now_ns;
  ++estimate_seq_;
  if (e.status == core::EstimateStatus::kOk) {
    channel_correction_ = {true, e.s_beta_rad, e.sigma_s_beta_rad, e.t_last_ns, estimate_seq_};
  }
  Bump(cc.estimates);
  cc.last_estimate_status.store(static_cast<std::uint8_t>(e.status), std::memory_order_relaxed);
  if (out.sink != nullptr) {
    out.sink->OnEstimate(channel_id_, out.worker, e, estimate_seq_, final_estimate);
  }
}

void ChannelPipeline::ClosePass(core::PassEnd end, PipelineOutput& out) {
  if (!passes_) return;
  PassPublisher publish(*this, out);
  passes_->Close(end, &out.finished, publish);
}

}  // namespace goniobias::service

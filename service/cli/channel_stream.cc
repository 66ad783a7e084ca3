#include "cli/channel_stream.h"

#include <cmath>

namespace goniobias::cli {

core::ChannelConfig RowRules(const EstimateSettings& settings) {
  core::ChannelConfig config;  // the service's default bounds, the command line's default sigmas
  config.default_sigma_beta_rad = settings.default_sigma_beta_rad;
  config.default_sigma_alpha_rad = settings.default_sigma_alpha_rad;
  return config;
}

std::optional<core::Sample> AcceptRow(const core::Sample& as_read, const core::ChannelConfig& rules,
                                      std::string* reason) {
  const core::Result<core::Sample> resolved = core::ResolveSample(as_read, rules);
  if (!resolved) {
    *reason = core::ToString(resolved.error().code);
    return std::nullopt;
  }
  core::Sample s = *resolved;
  s.alpha_rad = as_read.alpha_rad;  // as read: what --corrected-out and --tdm-out write back
  return s;
}

namespace {

core::PassConfig PassConfigOf(const EstimateSettings& settings) {
  core::PassConfig config = settings.passes;
  config.estimator = settings.estimator;
  config.keep_bins = core::ModelsPointing(settings.sensor);  // the sensor's pointing model
  return config;
}

}  // namespace

ChannelStream::ChannelStream(std::string channel_id, const EstimateSettings& settings,
                             bool keep_samples)
    : channel_id_(std::move(channel_id)),
      settings_(settings),
      row_rules_(RowRules(settings)),
      keep_samples_(keep_samples),
      pass_config_(PassConfigOf(settings)),
      pass_rules_{pass_config_, false, 0},
      stage_(pass_rules_, 0),
      options_(settings.estimator) {}

void ChannelStream::Refuse(const std::string& reason, std::size_t line) {
  auto& [count, lines] = refused_[reason];
  ++count;
  ++n_refused_;
  if (lines.size() < kMaxListedLines) lines.push_back(line);
}

void ChannelStream::ReleaseFirstPass() {
  first_raw_kept_ = false;
  std::vector<core::Sample>().swap(first_raw_);
}

void ChannelStream::OnClosedPass(const core::PassEstimate& pass,
                                 std::span<const core::Sample> /*samples*/, bool /*truncated*/) {
  passes_.push_back(pass);
  closes_.push_back(closing_);
}

void ChannelStream::Add(const core::Sample& as_read, std::size_t line) {
  if (!has_first_row_) {  // refused or not: live, its message makes the channel the worker's
    has_first_row_ = true;
    first_row_ = {true, as_read.t_ns, line};
  }
  placeholder_sigma_ = placeholder_sigma_ ||
                       (as_read.sigma_beta_rad == 0.0 && !settings_.default_sigma_beta_declared) ||
                       (as_read.sigma_alpha_rad == 0.0 && !settings_.default_sigma_alpha_declared);
  std::string reason;
  std::optional<core::Sample> accepted = AcceptRow(as_read, row_rules_, &reason);
  if (!accepted) {
    Refuse(reason, line);
    return;
  }
  core::Sample& s = *accepted;
  if (keep_samples_) samples_as_read_.push_back(s);
  s.alpha_rad = core::NormalizeAlphaRad(s.alpha_rad);
  if (keep_samples_) samples_.push_back(s);
  if (n_accepted_ == 0) t_first_ns_ = s.t_ns;
  t_last_ns_ = s.t_ns;
  ++n_accepted_;
  const std::size_t passes_before = passes_.size();
  closing_ = {false, s.t_ns, line};
  stage_.Add(s, &finished_, *this);
  const bool closed = passes_.size() > passes_before;
  if (!first_pass_open_) return;
  if (closed) {  // a second pass has begun: the summary is the passes' combination
    first_pass_open_ = false;
    ReleaseFirstPass();
    first_own_source_.reset();
    return;
  }
  if (first_own_source_) {
    first_own_source_->Add(s, nullptr);
    return;
  }
  if (!first_raw_kept_) return;
  first_raw_.push_back(s);
  if (first_raw_.size() <= pass_config_.max_pass_bins) return;
  // The pass outgrows its buffer: from now on its fit is over bins. The passes' own estimates are
  // declared-sigma ones; a channel that may resolve to residuals bins its first pass again with
  // that source (the same bins: the split and the binning do not depend on it).
  if (settings_.sigma_source.value_or(core::SigmaSource::kResiduals) ==
      core::SigmaSource::kResiduals) {
    core::PassConfig own = pass_config_;
    own.estimator.sigma_source = core::SigmaSource::kResiduals;
    first_own_source_.emplace(own);
    for (const core::Sample& r : first_raw_) first_own_source_->Add(r, nullptr);
  }
  ReleaseFirstPass();
}

void ChannelStream::Finish() {
  closing_ = first_row_;
  stage_.Close(core::PassEnd::kOpen, &finished_, *this);
  options_.sigma_source = settings_.sigma_source.value_or(
      placeholder_sigma_ ? core::SigmaSource::kResiduals : core::SigmaSource::kDeclared);
  if (passes_.size() > 1) {
    summary_ = SummarisePasses(channel_id_, static_cast<int>(n_accepted_), t_first_ns_, t_last_ns_,
                               passes_, closes_, settings_.sensor);
    return;
  }
  if (first_raw_kept_) {  // at most max_pass_bins samples: one fit over them
    summary_.estimate = core::EstimateBias(first_raw_, options_);
    ReleaseFirstPass();
    return;
  }
  // One pass of more samples than its buffer: the fit over its bins, with the channel's source.
  const core::PassEstimate& pass = passes_.front();
  core::BiasEstimate e = pass.estimate;
  if (options_.sigma_source != pass_config_.estimator.sigma_source && first_own_source_) {
    std::vector<core::PassEstimate> own;
    first_own_source_->Close(core::PassEnd::kOpen, &own);
    if (own.size() == 1) e = own.front().estimate;
    first_own_source_.reset();
  }
  // Counts in raw samples, as for a channel fitted sample by sample.
  if (pass.n_bins > 0) {
    const double per_bin = static_cast<double>(pass.n_raw_samples) / pass.n_bins;
    e.n_samples = e.n_samples == pass.n_bins
                      ? static_cast<int>(pass.n_raw_samples)
                      : static_cast<int>(std::llround(e.n_samples * per_bin));
    e.n_samples_window = static_cast<int>(pass.n_raw_samples);
  }
  e.t_first_ns = pass.t_first_ns;
  e.t_last_ns = pass.t_last_ns;
  summary_.estimate = e;
}

}  // namespace goniobias::cli

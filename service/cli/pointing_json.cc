#include "cli/pointing_json.h"

#include <cstddef>
#include <string>

#include "cli/estimate_report.h"
#include "common/pointing_terms.h"

namespace goniobias::cli {

using nlohmann::json;

json PointingModelToJson(const core::PointingFit& fit, const core::PointingFitConfig& config) {
  constexpr double kAs = core::kRadToArcsec;
  json terms = json::object();
  for (int i = 0; i < core::kPointingTermCount; ++i) {
    const core::PointingTermResult& r = fit.term[static_cast<std::size_t>(i)];
    terms[std::string(core::ToString(static_cast<core::PointingTerm>(i)))] = {
        {"state", std::string(core::ToString(r.state))},
        {"value_arcsec", NumberOrNull(r.value_rad * kAs)},
        {"sigma_arcsec", NumberOrNull(r.sigma_rad * kAs)},
        {"value_rad", NumberOrNull(r.value_rad)},
        {"sigma_rad", NumberOrNull(r.sigma_rad)},
        {"z", NumberOrNull(r.z)},
        {"significant", r.significant},
        {"variance_inflation", NumberOrNull(r.variance_inflation)},
        {"selection_chi2_drop", NumberOrNull(r.selection_chi2_drop)}};
  }
  json order = json::array();
  for (const core::PointingTerm t : fit.estimated_order)
    order.push_back(std::string(core::ToString(t)));
  const std::size_t n = fit.estimated_order.size();
  json cov = json::array(), corr = json::array();
  for (std::size_t i = 0; i < n; ++i) {
    json crow = json::array(), rrow = json::array();
    for (std::size_t j = 0; j < n; ++j) {
      crow.push_back(NumberOrNull(fit.covariance_rad2[i * n + j] * kAs * kAs));
      rrow.push_back(NumberOrNull(fit.correlation[i * n + j]));
    }
    cov.push_back(std::move(crow));
    corr.push_back(std::move(rrow));
  }
  json eig = json::array();
  for (const double v : fit.relative_eigenvalues) eig.push_back(NumberOrNull(v));
  json j = {{"status", std::string(core::ToString(fit.status))},
            {"configured_terms", PointingTermNames(config.terms)},
            {"candidate_terms", PointingTermNames(config.candidates)},
            {"terms", terms},
            {"estimated_terms", order},
            {"covariance_arcsec2", cov},
            {"correlation", corr},
            {"relative_eigenvalues", eig},
            {"chi2", NumberOrNull(fit.chi2)},
            {"dof", fit.dof},
            {"chi2_threshold", NumberOrNull(fit.chi2_threshold)},
            {"passes_used", fit.passes_used},
            {"samples_used", fit.samples_used},
            {"samples_left_out", fit.samples_left_out},
            {"iterations", fit.iterations},
            {"selection_false_alarm", config.selection_false_alarm},
            {"misfit_false_alarm", config.misfit_false_alarm}};
  j["reason"] = fit.reason.empty() ? json(nullptr) : json(std::string(fit.reason));
  return j;
}

}  // namespace goniobias::cli

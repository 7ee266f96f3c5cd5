#include "pivotal/report/headline.h"

#include <Eigen/Geometry>
#include <cmath>

#include "pivotal/cal/numbers.h"

namespace pivotal::pipeline {
namespace {

// RMS of the registration's error at a model-space point y, from the
// covariance of [ω; δt] (R_est = exp([ω]×) R, t_est = t + δt): the point
// moves by ω × (y − t) + δt.
double treAt(const RegisterRun& reg, const Eigen::Vector3d& y) {
  const Eigen::Vector3d r = y - reg.model_from_reference.block<3, 1>(0, 3);
  Eigen::Matrix<double, 3, 6> j;
  j.leftCols<3>() << 0, r.z(), -r.y(), -r.z(), 0, r.x(), r.y(), -r.x(), 0;
  j.rightCols<3>().setIdentity();
  return std::sqrt(std::max(0.0, (j * reg.covariance * j.transpose()).trace()));
}

void worse(Headline& h, double tre, const std::string& where) {
  if (!std::isfinite(tre)) return;
  if (!std::isfinite(h.tre_mm) || tre > h.tre_mm) {
    h.tre_mm = tre;
    h.tre_where = where;
  }
}

}  // namespace

Headline headlineOf(const SubjectResults& results, const TruthComparison* truth, const StudyGoals& goals) {
  Headline h;
  for (const SessionResults& s : results.sessions) {
    const RegisterRun* reg = s.registration;
    if (reg == nullptr || !reg->solved) continue;
    if (reg->landmarks && !reg->landmarks->predicted_tre.empty()) {
      for (const TargetTre& t : reg->landmarks->predicted_tre)
        worse(h, t.tre_with_tip_offset_mm, s.name + ": " + t.target);
    } else if (reg->surface && !reg->registered_sweep.empty()) {
      Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300);
      Eigen::Vector3d hi = -lo;
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (const io::CloudPoint& p : reg->registered_sweep) {
        lo = lo.cwiseMin(p.position_mm);
        hi = hi.cwiseMax(p.position_mm);
        sum += p.position_mm;
      }
      worse(h, treAt(*reg, sum / static_cast<double>(reg->registered_sweep.size())), s.name + ": sweep centroid");
      for (int c = 0; c < 8; ++c) {
        const Eigen::Vector3d corner((c & 1) ? hi.x() : lo.x(), (c & 2) ? hi.y() : lo.y(), (c & 4) ? hi.z() : lo.z());
        worse(h, treAt(*reg, corner), s.name + ": sweep bounding-box corner");
      }
    }
    if (truth != nullptr)
      if (const SessionTruth* st = truth->session(s.name);
          st != nullptr && st->registration && st->registration->true_tre_rms_mm) {
        const double t = *st->registration->true_tre_rms_mm;
        if (!std::isfinite(h.true_tre_mm) || t > h.true_tre_mm) h.true_tre_mm = t;
      }
  }
  if (std::isfinite(h.tre_mm)) h.tre95_mm = kTre95PerRms * h.tre_mm;
  if (results.calibration != nullptr && results.calibration->result.solved) {
    h.tip_sd_mm = results.calibration->result.tip_offset_sd_mm.norm();
    h.calibration_rms_mm = results.calibration->result.rms_error_mm;
  }
  if (!goals.any()) return h;
  h.verdict = "pass";
  const auto check = [&h](double goal, double value, const std::string& what) {
    if (goal <= 0.0 || h.verdict == "fail") return;
    if (!std::isfinite(value)) {
      // Not a pass: the figure the goal needs is not there (not registered, a
      // refused stage, a tool from a file).
      h.verdict = "incomplete";
      if (h.reason.empty()) h.reason = what + ": no figure to compare with the goal of " + fixed(goal, 3) + " mm";
    } else if (value > goal) {
      h.verdict = "fail";
      h.reason = what + " " + fixed(value, 3) + " mm > goal " + fixed(goal, 3) + " mm";
    }
  };
  check(goals.tre_mm, h.tre_mm, "predicted TRE");
  check(goals.tip_sd_mm, h.tip_sd_mm, "tip 1σ");
  check(goals.calibration_rms_mm, h.calibration_rms_mm, "calibration RMS");
  return h;
}

}  // namespace pivotal::pipeline

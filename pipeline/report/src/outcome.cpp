#include "pivotal/report/outcome.h"

#include <utility>

namespace pivotal::pipeline {
namespace {

// One table per enum: toString and its parse both read it.
template <typename E>
struct Name {
  E value;
  const char* text;
};

constexpr Name<StageStatus> kStageStatuses[] = {{StageStatus::kOk, "ok"},
                                                {StageStatus::kFailed, "failed"},
                                                {StageStatus::kError, "error"},
                                                {StageStatus::kNotRun, "not_run"},
                                                {StageStatus::kInterrupted, "interrupted"}};

constexpr Name<SubjectStatus> kSubjectStatuses[] = {{SubjectStatus::kComplete, "complete"},
                                                    {SubjectStatus::kFailed, "failed"},
                                                    {SubjectStatus::kError, "error"},
                                                    {SubjectStatus::kInterrupted, "interrupted"},
                                                    {SubjectStatus::kSkipped, "skipped"}};

constexpr Name<StageKind> kStageKinds[] = {
    {StageKind::kCalibration, "calibration"},   {StageKind::kLandmarks, "landmarks"}, {StageKind::kSweep, "sweep"},
    {StageKind::kRegistration, "registration"}, {StageKind::kReport, "report"},       {StageKind::kInputs, "inputs"}};

template <typename E, std::size_t N>
std::string nameOf(const Name<E> (&table)[N], E value) {
  for (const auto& n : table)
    if (n.value == value) return n.text;
  return "unknown";
}

template <typename E, std::size_t N>
std::optional<E> valueOf(const Name<E> (&table)[N], const std::string& text) {
  for (const auto& n : table)
    if (text == n.text) return n.value;
  return std::nullopt;
}

}  // namespace

std::string toString(StageStatus status) { return nameOf(kStageStatuses, status); }
std::string toString(SubjectStatus status) { return nameOf(kSubjectStatuses, status); }
std::string toString(StageKind kind) { return nameOf(kStageKinds, kind); }

std::optional<StageStatus> parseStageStatus(const std::string& text) { return valueOf(kStageStatuses, text); }
std::optional<SubjectStatus> parseSubjectStatus(const std::string& text) { return valueOf(kSubjectStatuses, text); }
std::optional<StageKind> parseStageKind(const std::string& text) { return valueOf(kStageKinds, text); }

StageOutcome::StageOutcome(std::string name_, StageKind kind_, StageStatus status_, std::string message_)
    : name(std::move(name_)), kind(kind_), status(status_), message(std::move(message_)) {}

void StageOutcome::fail(StageStatus why, std::string text) {
  status = why;
  message = std::move(text);
}

}  // namespace pivotal::pipeline

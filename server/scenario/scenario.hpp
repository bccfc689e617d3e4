#pragma once
// Scenario (API message, JSON case file) -> solver Case, with validation
// that names the offending field and the accepted range. Errors are values
// here: a bad scenario never throws.
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "core/case.hpp"
#include "slidewave/v1/scenario.pb.h"

namespace slidewave::scenario {

struct FieldError {
  std::string field;    // e.g. "numerics.dx", "fluids[1].rectangle.upper.z"
  std::string message;  // what is wrong and what is accepted
  bool limit = false;   // a resource limit of the server, not a malformed field
};

struct Translation {
  Case spec;
  std::vector<FieldError> errors;
  bool ok() const { return errors.empty(); }
};

// Hard limits of one run; a scenario beyond them is rejected.
struct Limits {
  double max_particles = 5e6;
  double max_duration_s = 1e5;
  // Steps a run may need at least (StepBound: eq. (10) with the fluid at
  // rest); a scenario with numerics.max_steps at or below it always passes.
  double max_steps = 1e8;
  // No resource limit: for a job already accepted under the limits the server
  // ran with then (a restarted server may have lower ones; it must not fail
  // a job it accepted).
  static Limits unlimited() {
    const double inf = std::numeric_limits<double>::infinity();
    return {inf, inf, inf};
  }
};

// Parses the proto3 JSON form. Unknown fields are errors, so that a typo in
// a case file is reported instead of silently ignored.
bool parseJson(const std::string& text, v1::Scenario& out, std::string& error);

Translation translate(const v1::Scenario& s, const Limits& limits = {});

// Sets every option of the scenario's numerics that it leaves out (the
// fields declared `optional`, the enums left UNSPECIFIED) to this build's
// default, so that the scenario says what a run of it does: a job's and a
// result's record, continued by a later build whose defaults changed, keeps
// the options it started with (docs/output-format.md, "Defaults are
// recorded").
// translate() gives the same Case for both. numerics.implicit_viscosity left
// out means "where it pays" (ViscousUpdate::kAuto), a choice of its own: left
// out.
void pinDefaults(v1::Scenario& s);

// The scenario a continuation of a run started with `stored` runs: `now` with
// each numerics option it leaves out taken from `stored`, then pinned. A
// stored scenario of a build before pinDefaults (options left out) gives this
// build's defaults.
v1::Scenario continuationOf(const v1::Scenario& stored, const v1::Scenario& now);

// The proto3 JSON form with the proto's field names (snake_case), as results
// record their scenario and case files are written; empty if it cannot be
// printed.
std::string toJson(const v1::Scenario& s);

// How the case `json` differs from `stored_json`, the case a result file was
// started with (its `scenario_json`): empty when they are the same scenario
// (formatting, field order and `description` aside), else the differing
// fields, one per line ("modified: numerics.dx: 0.0125 -> 0.025"). A stored
// text that does not parse (results written by tests, "{}") gives empty:
// nothing to compare with. For `slidewave-run --resume`: a checkpoint
// continues the run it was written for, not another case.
std::string scenarioDifference(const std::string& stored_json, const std::string& json);

// For `slidewave-run --extend`, which runs a result on to a longer duration:
// empty when `json` is the stored case with a longer numerics.duration and
// nothing else changed (description aside); else what stands in the way, one
// item per line: the other differing fields, a duration that is not longer,
// a stored case that is missing.
std::string extensionDifference(const std::string& stored_json, const std::string& json);
// The same for two messages (the server's continue_job). With `unfinished`
// (a run that was stopped before its end, e.g. a cancelled job) the stored
// duration itself is allowed too: the run is finished rather than extended.
std::string extensionDifference(const v1::Scenario& stored, const v1::Scenario& now,
                                bool unfinished = false);

// The fewest steps the run can take (StepBound of eq. (10) with the fluid at
// rest; the flow's speed and the force condition only add steps), or
// numerics.max_steps when that is smaller. The Courant limit usually sets it.
std::int64_t estimatedSteps(const Case& c);

// What results and summaries call the run-up, gauge and crest probes, in the
// order of Scenario.probes: a probe's `name`; else, for run-up, the site bank
// it names; else "bank<i>", "gauge<i>", "crest<i>". And the still-water level
// each run-up probe measures from: its own still_water_level, else the site's
// water_level, else 0.
struct ProbeInfo {
  std::vector<std::string> runup, gauges, crests;
  std::vector<double> runup_still_water;  // m
};
ProbeInfo probeInfo(const v1::Scenario& s);

// One line per error: "field: message".
std::string formatErrors(const std::vector<FieldError>& errors);

// Reads a case file into `out` (its text into json_text); I/O and parse
// errors come back as a FieldError on the field "file".
std::vector<FieldError> readCaseFile(const std::string& path, v1::Scenario& out,
                                     std::string* json_text = nullptr);

// Reads and translates a case file (readCaseFile, then translate).
Translation loadCaseFile(const std::string& path, std::string* json_text = nullptr,
                         const Limits& limits = {});

}  // namespace slidewave::scenario

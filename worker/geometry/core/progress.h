#pragma once
// Progress reporting and cooperative cancellation shared by every iterative stage.
//
//   std::stop_source stop;
//   FitReport report = fit(model, scan, settings, {.on_progress = log_it, .stop =
//   stop.get_token()});
//
// A stage checks `stop` between iterations and, when it fires, returns what it has with its
// report's termination set to "cancelled" (or a Cancelled status where no partial result makes
// sense). Callbacks run on the stage's thread and must be cheap.
#include <functional>
#include <stop_token>
#include <string>

namespace scanrig {

struct ProgressEvent {
  std::string stage;    ///< "decode", "register", "fit", "map", "reconstruct", "evaluate", ...
  double fraction = 0;  ///< of this stage, in [0, 1]
  std::string message;  ///< optional human-readable detail ("T = 2.1e-4 m^2, step 3")
};

struct StageControl {
  std::function<void(const ProgressEvent&)> on_progress;  ///< may be empty
  std::stop_token stop;                                   ///< default: never fires

  void report(const std::string& stage, double fraction, const std::string& message = "") const {
    if (on_progress) on_progress(ProgressEvent{stage, fraction, message});
  }
  bool cancelled() const { return stop.stop_requested(); }
};

}  // namespace scanrig

// The reports' iteration_log (runs/iteration_log.hpp).
#include "declash/runs/iteration_log.hpp"

#include <cmath>
#include <utility>

namespace declash {

IterationLog::Callback IterationLog::recorder(const StepSolver& solver, Callback progress) {
    return [this, &solver, progress = std::move(progress)](const StepStatus& s, double seconds) {
        record(s, solver.last_profile().total());
        if (progress) progress(s, seconds);
    };
}

void IterationLog::record(const StepStatus& s, double ms) {
    const Entry e{s.colliding_molecules, s.out_of_place, float(ms), s.active_atoms};
    if (s.resting) {
        final_ = e;
        has_final_ = true;
    } else {
        steps_.push_back(e);
        has_final_ = false;
    }
}

void IterationLog::finish(const StepSolver& solver, const RunResult& run) {
    if (run.converged && has_final_) return; // the resting step was recorded
    const StepStatus& s = run.final_status;
    final_ = Entry{s.colliding_molecules, s.out_of_place, float(solver.last_profile().total()), s.active_atoms};
    has_final_ = true;
}

nlohmann::json IterationLog::json() const {
    nlohmann::json out = nlohmann::json::array();
    auto add = [&](const Entry& e) {
        out.push_back({{"iteration", out.size() + 1},
                       {"colliding", e.colliding},
                       {"out_of_place", e.out_of_place},
                       {"active_atoms", e.active_atoms},
                       {"ms", std::round(double(e.ms) * 1000.0) / 1000.0}}); // to the microsecond
    };
    for (const Entry& e : steps_) add(e);
    if (has_final_) add(final_);
    return out;
}

} // namespace declash

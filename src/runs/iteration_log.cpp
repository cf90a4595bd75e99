// The reports' iteration_log (runs/iteration_log.hpp).
#include "declash/runs/iteration_log.hpp"

#include <algorithm>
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

IterationLog::QuietSteps IterationLog::quiet_steps(uint64_t atoms, uint64_t molecules) const {
    std::vector<float> full, active;
    for (const Entry& e : steps_) {
        if (double(e.colliding) > 0.01 * double(molecules)) continue;
        (e.active_atoms == atoms ? full : active).push_back(e.ms);
    }
    auto median = [](std::vector<float>& v) {
        if (v.empty()) return 0.0;
        std::sort(v.begin(), v.end());
        const size_t n = v.size();
        return n % 2 ? double(v[n / 2]) : 0.5 * (double(v[n / 2 - 1]) + double(v[n / 2]));
    };
    QuietSteps q;
    q.full_steps = uint32_t(full.size());
    q.active_set_steps = uint32_t(active.size());
    q.full_median_ms = median(full);
    q.active_set_median_ms = median(active);
    return q;
}

nlohmann::json IterationLog::quiet_json(const QuietSteps& q) {
    auto ms = [](double v) { return std::round(v * 1000.0) / 1000.0; };
    return {{"full_steps", q.full_steps},
            {"full_median_ms", ms(q.full_median_ms)},
            {"active_set_steps", q.active_set_steps},
            {"active_set_median_ms", ms(q.active_set_median_ms)}};
}

} // namespace declash

// The clash rule shared by check and resolve, and the stage-profile JSON of the reports
// (runs.hpp).
#include <sstream>
#include <stdexcept>

#include "declash/runs/runs.hpp"

namespace declash {

nlohmann::json profile_json(const StageProfile& p, double divisor) {
    nlohmann::json j = nlohmann::json::object();
    const double d = divisor > 0 ? divisor : 1.0;
    for (const StageInfo& s : pipeline_stages) j[s.name] = p[s.stage] / d;
    j["total"] = p.total() / d;
    return j;
}

nlohmann::json jams_json(const StepStatus& s) {
    const JamCounts& b = s.jams_broken;
    return {{"jammed", s.jammed},
            {"broken", {{"push", b.push}, {"pose_trial", b.pose_trial}, {"relocation", b.relocation},
                        {"total", b.total()}}}};
}

ClashCriterion ClashRule::criterion() const {
    ClashCriterion c;
    if (mode == RadiusMode::vdw) {
        c.radius = radius.data();
        c.overlap_tolerance = float(tolerance);
    } else {
        c.distance = float(tolerance);
    }
    return c;
}

ClashRule make_clash_rule(const ClashRuleOptions& o, const std::vector<std::string>& elements,
                          double uniform_max) {
    ClashRule r;
    if (!parse_radius_mode(o.radii, r.mode)) throw std::runtime_error("--radii must be uniform or vdw");
    if (!parse_rigid_unit(o.rigid, r.unit)) throw std::runtime_error("--rigid must be residue or chain");
    const bool vdw = r.mode == RadiusMode::vdw;
    r.tolerance = o.tolerance_given ? o.tolerance : vdw ? 0.4 : 2.0;
    if (vdw && r.tolerance > 2.0)
        throw std::runtime_error("--tolerance with --radii vdw (the overlap allowed) must be at most 2 Å");
    if (!vdw && !(r.tolerance > 0.0 && r.tolerance <= uniform_max)) {
        std::ostringstream limit; // "20", "100": as the CLI has always written it
        limit << uniform_max;
        throw std::runtime_error("--tolerance with --radii uniform (the clash distance) must be more "
                                 "than 0 and at most " + limit.str() + " Å");
    }
    if (vdw) r.radius = vdw_radii(elements, float(o.radius_scale));
    return r;
}

} // namespace declash

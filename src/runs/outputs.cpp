// check_distinct_outputs (runs.hpp): the output paths of a command, refused before any work.
#include <filesystem>
#include <stdexcept>

#include "declash/io/structure_io.hpp"
#include "declash/runs/runs.hpp"

namespace declash {

void check_distinct_outputs(const std::vector<std::string>& paths, bool overwrite) {
    std::vector<std::filesystem::path> seen;
    for (const std::string& path : paths) {
        if (path.empty()) continue;
        check_output_path(path, overwrite);
        // absolute first: weakly_canonical leaves "a.pdb" relative but makes "./a.pdb" absolute.
        const std::filesystem::path canonical = std::filesystem::weakly_canonical(std::filesystem::absolute(path));
        for (const std::filesystem::path& other : seen)
            if (canonical == other) throw std::invalid_argument(path + " is named for two outputs");
        seen.push_back(canonical);
    }
}

} // namespace declash

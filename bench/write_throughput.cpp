// declash_write_bench: the write phase of every structure writer, in MB/s (docs/io.md,
// "Writing"). Builds a vesicle of about ATOMS atoms (not solved) and a packing of ATOMS / 3
// waters in a box of 0.0037 waters per Å³ (solved for a few iterations), then writes each output
// REPS times through OutputBatch into DIR and prints the best time of each, with 1 and 2 threads
// (or THREADS...). Never run by the tests.
//
// usage: declash_write_bench [ATOMS=1000000] [REPS=3] [DIR=/tmp] [THREADS...]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "declash/io/output_files.hpp"
#include "declash/io/pack_output.hpp"
#include "declash/runs/runs.hpp"

using namespace declash;

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

template <class Add>
void measure(const std::string& what, const std::string& path, int threads, int reps, Add&& add) {
    double best = 1e300;
    for (int r = 0; r < reps; ++r) {
        const auto t0 = std::chrono::steady_clock::now();
        OutputBatch batch(/*overwrite=*/true, WriteSettings{threads});
        add(batch);
        batch.publish();
        best = std::min(best, seconds_since(t0));
    }
    const double mb = double(std::filesystem::file_size(path)) / 1e6;
    std::printf("%-26s %d thread%s  %8.1f MB  %7.3f s  %6.0f MB/s\n", what.c_str(), threads,
                threads == 1 ? " " : "s", mb, best, mb / best);
    std::fflush(stdout);
}

} // namespace

int main(int argc, char** argv) {
    const uint64_t atoms = argc > 1 ? std::strtoull(argv[1], nullptr, 10) : 1000000;
    const int reps = argc > 2 ? std::atoi(argv[2]) : 3;
    const std::string dir = argc > 3 ? argv[3] : "/tmp";
    std::vector<int> threads;
    for (int i = 4; i < argc; ++i) threads.push_back(std::atoi(argv[i]));
    if (threads.empty()) threads = {1, 2};

    VesicleJob vjob;
    vjob.atoms = atoms;
    vjob.solver.max_iterations = 0;
    vjob.settings = settle_solver_settings(vjob.solver);
    const VesicleRun v = run_vesicle_job(plan_vesicle_job(vjob), vjob, {}, {});
    std::printf("vesicle: %zu atoms in %zu molecules\n", v.x.size(), v.scene.molecules.size());

    const std::string water = dir + "/declash_write_bench_water.pdb";
    write_file_atomically(water,
                          "HETATM    1  O   HOH     1      10.203   7.604  12.673  1.00  0.00           O\n"
                          "HETATM    2  H1  HOH     1       9.626   6.787  12.673  1.00  0.00           H\n"
                          "HETATM    3  H2  HOH     1       9.626   8.420  12.673  1.00  0.00           H\n"
                          "END\n");
    const uint64_t waters = std::max<uint64_t>(1, atoms / 3);
    const double side = std::cbrt(double(waters) / 0.0037);
    std::vector<PackRun> packs;
    for (const char* ext : {"pdb", "xyz", "cif"}) {
        PackJob job;
        job.text = "tolerance 2.0\nseed 3\noutput w." + std::string(ext) + "\nstructure " + water +
                   "\n  number " + std::to_string(waters) + "\n  inside box 0 0 0 " +
                   std::to_string(side) + " " + std::to_string(side) + " " + std::to_string(side) +
                   "\nend structure\n";
        job.max_iterations = 30;
        packs.push_back(prepare_pack_job(job));
        run_pack_job(packs.back(), job, {}, {});
    }
    std::printf("pack: %zu atoms in %zu molecules\n", packs[0].x.size(), packs[0].pack.scene.molecules.size());

    for (int t : threads) {
        const std::string cif = dir + "/declash_write_bench.cif";
        measure("vesicle mmCIF", cif, t, reps, [&](OutputBatch& b) {
            b.add_scene_mmcif(cif, v.scene, v.title, v.x.data(), v.y.data(), v.z.data());
        });
        measure("vesicle mmCIF.gz", cif + ".gz", t, reps, [&](OutputBatch& b) {
            b.add_scene_mmcif(cif + ".gz", v.scene, v.title, v.x.data(), v.y.data(), v.z.data());
        });
        for (const PackRun& r : packs) {
            const std::string path = dir + "/declash_write_bench_pack." + r.format;
            measure("pack " + r.format, path, t, reps, [&](OutputBatch& b) {
                if (r.format == "mmcif")
                    b.add_scene_mmcif(path, r.pack.scene, r.title, r.fx.data(), r.fy.data(), r.fz.data());
                else
                    b.add_stream(path, [&](std::FILE* f) {
                        FileSink sink(f);
                        r.write(sink, b.write_settings());
                    });
            });
        }
        const PackRun& r = packs[0];
        const std::string md = dir + "/declash_write_bench_md.pdb";
        measure("MD-style PDB", md, t, reps, [&](OutputBatch& b) {
            b.add_stream(md, [&](std::FILE* f) {
                write_md_pdb(f, r.input, r.pack, r.files, {0}, r.x.data(), r.y.data(), r.z.data(), r.title,
                             b.write_settings());
            });
        });
    }
    for (const char* name : {"declash_write_bench.cif", "declash_write_bench.cif.gz", "declash_write_bench_pack.pdb",
                             "declash_write_bench_pack.xyz", "declash_write_bench_pack.mmcif",
                             "declash_write_bench_md.pdb", "declash_write_bench_water.pdb"})
        std::filesystem::remove(dir + "/" + name);
}

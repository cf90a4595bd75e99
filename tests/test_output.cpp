// The streamed, chunked structure writers (chunked_output, number_text, mmcif_write,
// pack_output, structure_edit): the hand-made number formats against the formatting each copies
// (gemmi's stb_sprintf, fmt, glibc's printf), the chunk writer's order and errors, and every
// writer with chunks of a few atoms on 1 to 3 threads: byte for byte the text of one thread and
// one chunk, and read back by gemmi (read_atom_table) or parsed as the atoms and coordinates of
// the model.
#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gemmi/sprintf.hpp> // gemmi::to_str, the mmCIF coordinate format put_cif_float copies

#include "declash/io/chunked_output.hpp"
#include "declash/io/mmcif_write.hpp"
#include "declash/io/number_text.hpp"
#include "declash/io/output_files.hpp"
#include "declash/io/pack_output.hpp"
#include "declash/io/structure_edit.hpp"
#include "declash/io/structure_io.hpp"
#include "declash/runs/runs.hpp"
#include "test_util.hpp"

namespace declash::test {
namespace {

namespace fs = std::filesystem;


float float_of_bits(uint32_t bits) {
    float v;
    std::memcpy(&v, &bits, sizeof v);
    return v;
}

// Floats to compare a formatter on: the ends of its fast range and of every binade in it, exact
// ties of 9 significant digits (odd multiples of 2^-7 above 128: 128.0078125 has 10), powers of
// ten, zeros, infinities, NaN, subnormals, and random bit patterns of every exponent.
std::vector<float> float_cases(size_t random) {
    std::vector<float> v = {0.0f, -0.0f, INFINITY, -INFINITY, NAN, 1e-45f, 1e-40f, 1e-7f, 1e-5f,
                            0.001f, 0.1f, 1.0f, 10.0f, 100.0f, 1000.0f, 1e4f, 1e5f, 1e6f, 1e9f, 1e30f,
                            3.4e38f, 12345.678f, -0.001f, 0.0009765625f, 131072.0f, 131071.99f,
                            99.9999999f, 999.99994f, 0.00099999f, 9.99999905f};
    for (int e = -12; e <= 19; ++e) {
        const uint32_t base = uint32_t(e + 127) << 23;
        for (uint32_t d : {0u, 1u, 2u, 0x7ffffeu, 0x7fffffu}) v.push_back(float_of_bits(base + d));
    }
    for (int k = 1; k < 4000; k += 2) v.push_back(128.0f + float(k) / 128.0f);       // ties
    for (int k = 1; k < 4000; k += 2) v.push_back(1024.0f + float(k) / 16.0f);       // ties
    for (int k = 1; k < 4000; k += 2) v.push_back(float(k) / 4096.0f);               // fixed6 ties
    std::mt19937 rng(7);
    for (size_t i = 0; i < random; ++i) {
        const uint32_t exponent = 100 + rng() % 60; // 2^-27 .. 2^32
        v.push_back(float_of_bits((exponent << 23) | (rng() & 0x807fffff)));
    }
    const size_t n = v.size();
    for (size_t i = 0; i < n; ++i) v.push_back(-v[i]);
    return v;
}

TEST(NumberText, CifFloatIsGemmisToStr) {
    for (float v : float_cases(400000)) {
        char out[64];
        const std::string mine(out, put_cif_float(out, v));
        ASSERT_EQ(mine, gemmi::to_str(double(v))) << "bits " << std::hex << [&] {
            uint32_t b;
            std::memcpy(&b, &v, 4);
            return b;
        }();
    }
}

TEST(NumberText, Fixed6IsFmts) {
    std::vector<double> cases;
    for (float v : float_cases(400000)) cases.push_back(double(v));
    for (double v : {0.1, -0.1, 1.0000005, 2.5e-7, -2.5e-7, 123456.1234565, 1e19, 1e-20}) cases.push_back(v);
    for (double v : cases) {
        if (std::fabs(v) >= 1e20) continue; // longer than put_fixed6_w14's 32 characters
        char out[64];
        const std::string mine(out, put_fixed6_w14(out, v));
        ASSERT_EQ(mine, fmt::format("{:14.6f}", v)) << fmt::format("{:.17g}", v);
    }
}

TEST(NumberText, Fixed3IsPrintfs) {
    std::vector<double> cases = {0.0, -0.0, -0.0004, -0.0005, 0.0005, 0.0015, 0.0025, -1e-300,
                                 999.9995, -999.9995, 9999.999, -999.999, 1e6, -1e6, 1e19, -1e19,
                                 NAN, INFINITY, -INFINITY};
    for (long k = -999999; k <= 9999999; k += 7) cases.push_back(double(k) / 1000.0); // milli grid
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> d(-2000.0, 12000.0);
    for (int i = 0; i < 300000; ++i) {
        const double v = d(rng);
        cases.push_back(v);
        cases.push_back(std::round(v * 1000.0) / 1000.0);
    }
    for (double v : cases) {
        char out[64], ref[64];
        const std::string mine(out, put_fixed3_w8(out, v));
        std::snprintf(ref, sizeof ref, "%8.3f", v);
        ASSERT_EQ(mine, std::string(ref)) << fmt::format("{:.17g}", v);
    }
}

// The text `write` writes, with `settings`.
template <class Write>
std::string rendered(const WriteSettings& settings, Write&& write) {
    return render_text([&](std::FILE* f) { write(f, settings); });
}

// The settings every writer is compared over: one chunk on one thread, then chunks of 1, 7 and
// 1000 atoms on 1, 2 and 3 threads.
std::vector<WriteSettings> chunkings() {
    std::vector<WriteSettings> s = {{1, size_t(1) << 30}};
    for (size_t chunk : {1, 7, 1000})
        for (int threads : {1, 2, 3}) s.push_back({threads, chunk});
    s.push_back({}); // the defaults
    return s;
}

template <class Write>
void expect_same_for_any_chunking(const std::string& what, Write&& write) {
    const std::vector<WriteSettings> all = chunkings();
    const std::string reference = rendered(all[0], write);
    ASSERT_FALSE(reference.empty()) << what;
    for (const WriteSettings& s : all)
        EXPECT_TRUE(rendered(s, write) == reference)
            << what << ": chunks of " << s.chunk_atoms << " atoms on " << s.threads << " threads differ";
}

TEST(ChunkedOutput, ChunksAreWrittenInOrderOnAnyThreadCount) {
    std::string expected;
    for (size_t c = 0; c < 5000; ++c) expected += std::to_string(c) + std::string(c % 13, '.') + "\n";
    for (int threads : {1, 2, 3, 8}) {
        const std::string text = render_text([&](std::FILE* f) {
            write_chunks(f, 5000, WriteSettings{threads, 1}, [](size_t c, std::string& t) {
                EXPECT_TRUE(t.empty());
                t += std::to_string(c) + std::string(c % 13, '.') + "\n";
            });
        });
        EXPECT_TRUE(text == expected) << threads << " threads";
    }
}

TEST(ChunkedOutput, TheLowestChunksErrorIsThrownAndNothingFromItOnIsWritten) {
    for (int threads : {1, 2, 3}) {
        std::string text;
        try {
            text = render_text([&](std::FILE* f) {
                write_chunks(f, 400, WriteSettings{threads, 1}, [](size_t c, std::string& t) {
                    if (c == 150 || c == 151 || c == 390) throw std::runtime_error("chunk " + std::to_string(c));
                    t = std::to_string(c) + "\n";
                });
            });
            ADD_FAILURE() << "no exception";
        } catch (const std::runtime_error& e) {
            EXPECT_STREQ(e.what(), "chunk 150") << threads << " threads";
        }
    }
    // What reached the file: exactly chunks 0..149.
    std::FILE* f = std::tmpfile();
    ASSERT_NE(f, nullptr);
    EXPECT_THROW(write_chunks(f, 400, WriteSettings{2, 1},
                              [](size_t c, std::string& t) {
                                  if (c == 150) throw std::runtime_error("stop");
                                  t = std::to_string(c) + "\n";
                              }),
                 std::runtime_error);
    std::fflush(f);
    std::rewind(f);
    std::string got, expected;
    for (int ch; (ch = std::fgetc(f)) != EOF;) got += char(ch);
    std::fclose(f);
    for (size_t c = 0; c < 150; ++c) expected += std::to_string(c) + "\n";
    EXPECT_EQ(got, expected);
}

TEST(ChunkedOutput, AFailedWriteThrows) {
    std::FILE* full = std::fopen("/dev/full", "wb"); // every write fails with ENOSPC
    if (!full) GTEST_SKIP() << "no /dev/full";
    std::setvbuf(full, nullptr, _IONBF, 0);
    for (int threads : {1, 2}) {
        try {
            write_chunks(full, 100, WriteSettings{threads, 1}, [](size_t, std::string& t) { t = "text\n"; });
            ADD_FAILURE() << "no exception";
        } catch (const std::runtime_error& e) {
            EXPECT_NE(std::string(e.what()).find("disk full"), std::string::npos) << e.what();
        }
    }
    std::fclose(full);
}

// A packing of 10,100 waters (so chains and residue numbers wrap at 9999) with CONECT records,
// and 30 two-residue molecules on a chain of their own with residue numbers per input residue;
// solved for one iteration (the writers do not care whether it is clean).
struct SmallPacking {
    TempDir dir;
    PackRun run;
    SmallPacking(const std::string& extra_keywords) {
        dir.write("water.pdb",
                  "HETATM    1  O   HOH     1      10.203   7.604  12.673  1.00  0.00           O\n"
                  "HETATM    2  H1  HOH     1       9.626   6.787  12.673  1.00  0.00           H\n"
                  "HETATM    3  H2  HOH     1       9.626   8.420  12.673  1.00  0.00           H\n"
                  "CONECT    1    2    3\n"
                  "END\n");
        dir.write("dimer.pdb",
                  "ATOM      1  N   GLY A   1       0.000   0.000   0.000  1.00  0.00           N\n"
                  "ATOM      2  CA  GLY A   1       1.450   0.000   0.000  1.00  0.00           C\n"
                  "ATOM      3  N   GLY A   2       2.100   1.200   0.000  1.00  0.00           N\n"
                  "ATOM      4  CA  GLY A   2       3.550   1.200   0.300  1.00  0.00           C\n"
                  "END\n");
        PackJob job;
        job.text = "tolerance 2.0\noutput out.pdb\nseed 5\n" + extra_keywords +
                   "structure water.pdb\n  number 10100\n  inside box 0 0 0 70 70 70\nend structure\n"
                   "structure dimer.pdb\n  number 30\n  chain D\n  resnumbers 2\n"
                   "  inside box 0 0 0 70 70 70\nend structure\n";
        job.input_dir = dir.path.string();
        job.max_iterations = 1;
        job.threads = 2;
        run = prepare_pack_job(job);
        run_pack_job(run, job, {}, {});
    }
};

// The file's atoms as gemmi reads them: names and coordinates (to `tolerance`), of the first
// `compared` atoms (all by default; gemmi may regroup the residues of molecules that repeat their
// file's chain and residue numbers).
void expect_atoms_read_back(const std::string& path, const Scene& scene, const std::vector<double>& x,
                            const std::vector<double>& y, const std::vector<double>& z, double tolerance,
                            size_t compared = SIZE_MAX) {
    const AtomTable t = read_atom_table(path);
    ASSERT_EQ(t.x.size(), scene.atom_count()) << path;
    size_t i = 0, mismatches = 0;
    for (const Molecule& m : scene.molecules)
        for (const BodyAtom& b : scene.types[m.type].atoms) {
            if (i >= compared) break;
            std::string name = b.name;
            name.erase(0, name.find_first_not_of(' '));
            name.erase(name.find_last_not_of(' ') + 1);
            if (t.atom_name[i] != name || std::fabs(t.x[i] + t.origin[0] - x[i]) > tolerance ||
                std::fabs(t.y[i] + t.origin[1] - y[i]) > tolerance ||
                std::fabs(t.z[i] + t.origin[2] - z[i]) > tolerance)
                if (++mismatches < 5)
                    ADD_FAILURE() << path << ": atom " << i << " " << t.atom_name[i] << " vs " << name << " at "
                                  << t.x[i] + t.origin[0] << " vs " << x[i];
            ++i;
        }
    EXPECT_EQ(mismatches, 0u) << path;
}

TEST(StreamedWriters, SceneMmcifForAnyChunkingIsGemmisAndReadsBack) {
    SmallPacking p("");
    const PackRun& r = p.run;
    const Scene& scene = r.pack.scene;
    auto write = [&](std::FILE* f, const WriteSettings& s) {
        write_scene_mmcif(f, scene, "chunks 'test'", r.fx.data(), r.fy.data(), r.fz.data(), s);
    };
    expect_same_for_any_chunking("mmCIF", write);
    const std::string text = rendered(WriteSettings{2, 7}, write);
    EXPECT_TRUE(text == scene_mmcif_text(scene, "chunks 'test'", r.fx.data(), r.fy.data(), r.fz.data(), MmcifRows::gemmi))
        << "the streamed text is not gemmi's document writer's";
    const std::string path = p.dir.write("w.cif", text);
    std::vector<double> x(r.fx.begin(), r.fx.end()), y(r.fy.begin(), r.fy.end()), z(r.fz.begin(), r.fz.end());
    expect_atoms_read_back(path, scene, x, y, z, 2e-5);
    // One and two molecules: _struct_asym as a pair, or a loop of two rows (gemmi's own cases).
    // Without molecules the _atom_site loop is written with its tags and no rows, as before
    // (gemmi's writer leaves the empty loop out).
    for (size_t n : {0, 1, 2}) {
        Scene s = scene;
        s.molecules.resize(n);
        std::vector<float> fx, fy, fz;
        world_coordinates(s, fx, fy, fz);
        const std::string fast = scene_mmcif_text(s, "t", fx.data(), fy.data(), fz.data(), MmcifRows::fast, WriteSettings{2, 1});
        const std::string reference = scene_mmcif_text(s, "t", fx.data(), fy.data(), fz.data(), MmcifRows::gemmi);
        if (n > 0) {
            EXPECT_EQ(fast, reference) << n << " molecules";
        } else {
            EXPECT_EQ(fast.substr(0, reference.size()), reference);
            EXPECT_EQ(fast.substr(reference.size(), 26), "loop_\n_atom_site.group_PDB");
            EXPECT_EQ(fast.back(), '\n');
        }
    }
}

TEST(StreamedWriters, PackPdbXyzAndMdPdbForAnyChunkingReadBack) {
    for (const std::string keywords : {"", "add_amber_ter\nhexadecimal_indices\nadd_box_sides 1.0\n"}) {
        SmallPacking p(keywords);
        const PackRun& r = p.run;
        const Scene& scene = r.pack.scene;
        auto pdb = [&](std::FILE* f, const WriteSettings& s) {
            write_pack_pdb(f, r.input, r.pack, r.files, r.x.data(), r.y.data(), r.z.data(), r.title, s);
        };
        expect_same_for_any_chunking("pack PDB " + keywords, pdb);
        const std::string pdb_text = rendered(WriteSettings{3, 7}, pdb);
        EXPECT_NE(pdb_text.find("CONECT"), std::string::npos);
        if (keywords.empty()) {
            expect_atoms_read_back(p.dir.write("w.pdb", pdb_text), scene, r.x, r.y, r.z, 2e-5);
        } else { // a TER after every molecule, and CRYST1
            size_t ters = 0;
            for (size_t at = pdb_text.find("\nTER\n"); at != std::string::npos; at = pdb_text.find("\nTER\n", at + 1)) ++ters;
            EXPECT_EQ(ters, scene.molecules.size());
            EXPECT_NE(pdb_text.find("\nCRYST1"), std::string::npos);
        }

        // MD-style PDB with a chain per structure (chains also change every 9999 residues).
        const std::vector<uint32_t> segment = {0, 1};
        auto md = [&](std::FILE* f, const WriteSettings& s) {
            write_md_pdb(f, r.input, r.pack, r.files, segment, r.x.data(), r.y.data(), r.z.data(), r.title, s);
        };
        expect_same_for_any_chunking("MD PDB", md);
        const std::string md_text = rendered(WriteSettings{2, 1000}, md);
        size_t ters = 0;
        for (size_t at = md_text.find("\nTER\n"); at != std::string::npos; at = md_text.find("\nTER\n", at + 1)) ++ters;
        EXPECT_EQ(ters, 2u + 30u) << "TER after the waters' two chains and after each dimer's";
        expect_atoms_read_back(p.dir.write("md.pdb", md_text), scene, r.x, r.y, r.z, 2e-5, 3 * 10100);

        // xyz of the float coordinates (as pack writes them): parsed here, element and 6 decimals.
        const std::vector<double> fx(r.fx.begin(), r.fx.end()), fy(r.fy.begin(), r.fy.end()), fz(r.fz.begin(), r.fz.end());
        auto xyz = [&](std::FILE* f, const WriteSettings& s) {
            write_pack_xyz(f, r.pack, r.files, fx.data(), fy.data(), fz.data(), r.title, s);
        };
        expect_same_for_any_chunking("xyz", xyz);
        std::istringstream in(rendered(WriteSettings{2, 7}, xyz));
        size_t count = 0;
        std::string title;
        in >> count;
        std::getline(in, title);
        std::getline(in, title);
        ASSERT_EQ(count, scene.atom_count());
        size_t i = 0;
        for (size_t m = 0; m < scene.molecules.size(); ++m)
            for (size_t a = 0; a < r.files[r.pack.structure_of[m]].elements.size(); ++a, ++i) {
                std::string element;
                double v[3];
                in >> element >> v[0] >> v[1] >> v[2];
                ASSERT_EQ(element, r.files[r.pack.structure_of[m]].elements[a]) << "atom " << i;
                ASSERT_NEAR(v[0], fx[i], 5.1e-7);
                ASSERT_NEAR(v[1], fy[i], 5.1e-7);
                ASSERT_NEAR(v[2], fz[i], 5.1e-7);
            }
        EXPECT_EQ(i, count);
    }
}

// The packing's mmCIF: the same bytes for any chunking, and gemmi reads from it what it reads
// from the PDB writer's file of the same packing (atom by atom: name, chain, residue name and
// number, coordinates), with one _struct_conn row per CONECT bond (two per water).
TEST(StreamedWriters, PackMmcifForAnyChunkingReadsBackAsThePdb) {
    SmallPacking p("");
    const PackRun& r = p.run;
    auto cif = [&](std::FILE* f, const WriteSettings& s) {
        write_pack_mmcif(f, r.input, r.pack, r.files, r.fx.data(), r.fy.data(), r.fz.data(), r.title, s);
    };
    expect_same_for_any_chunking("pack mmCIF", cif);
    const std::string cif_text = rendered(WriteSettings{2, 7}, cif);
    const std::string pdb_text = rendered(WriteSettings{1, 4096}, [&](std::FILE* f, const WriteSettings& s) {
        write_pack_pdb(f, r.input, r.pack, r.files, r.x.data(), r.y.data(), r.z.data(), r.title, s);
    });
    const AtomTable from_cif = read_atom_table(p.dir.write("w.cif", cif_text));
    const AtomTable from_pdb = read_atom_table(p.dir.write("w.pdb", pdb_text));
    ASSERT_EQ(from_cif.x.size(), r.pack.scene.atom_count());
    ASSERT_EQ(from_pdb.x.size(), from_cif.x.size());
    size_t mismatches = 0;
    for (size_t i = 0; i < from_cif.x.size(); ++i) {
        const ResidueLabel& c = from_cif.residues[from_cif.residue[i]];
        const ResidueLabel& d = from_pdb.residues[from_pdb.residue[i]];
        if (c.chain != d.chain || c.name != d.name || c.seqid != d.seqid || from_cif.atom_name[i] != from_pdb.atom_name[i] ||
            std::fabs(from_cif.x[i] + from_cif.origin[0] - (from_pdb.x[i] + from_pdb.origin[0])) > 2e-5)
            if (++mismatches < 5)
                ADD_FAILURE() << "atom " << i << ": " << c.chain << " " << c.name << " " << c.seqid << " vs "
                              << d.chain << " " << d.name << " " << d.seqid;
    }
    EXPECT_EQ(mismatches, 0u);
    size_t rows = 0;
    for (size_t at = cif_text.find("\ncovale"); at != std::string::npos; at = cif_text.find("\ncovale", at + 1)) ++rows;
    EXPECT_EQ(rows, 2u * 10100u);
}

TEST(StreamedWriters, ResolveOutputsForAnyChunkingHoldTheMotions) {
    SmallPacking p("");
    const PackRun& r = p.run;
    const std::string pdb = p.dir.write("in.pdb", rendered(WriteSettings{}, [&](std::FILE* f, const WriteSettings& s) {
        write_pack_pdb(f, r.input, r.pack, r.files, r.x.data(), r.y.data(), r.z.data(), r.title, s);
    }));
    const std::string cif = p.dir.write("in.cif", scene_mmcif_text(r.pack.scene, "t", r.fx.data(), r.fy.data(), r.fz.data()));
    for (const std::string& input : {pdb, cif}) {
        EditableStructure st(input);
        // Every other residue moved by (1.5, -2, 0.25) Å.
        std::vector<uint32_t> body(st.table().residues.size());
        for (size_t i = 0; i < body.size(); ++i) body[i] = uint32_t(i % 2);
        RigidMotion moved;
        moved.identity = false;
        moved.to[0] = 1.5, moved.to[1] = -2.0, moved.to[2] = 0.25;
        st.apply_motions(body, {RigidMotion{}, moved});
        std::vector<double> x, y, z;
        st.output_coordinates(x, y, z);
        for (const StructureFormat format : {StructureFormat::pdb, StructureFormat::mmcif}) {
            auto write = [&](std::FILE* f, const WriteSettings& s) { st.write(f, format, s); };
            const std::string what = input + (format == StructureFormat::pdb ? " as PDB" : " as mmCIF");
            expect_same_for_any_chunking(what, write);
            const std::string text = rendered(WriteSettings{2, 7}, write);
            EXPECT_TRUE(text == st.text(format)) << what;
            const std::string out = p.dir.write(format == StructureFormat::pdb ? "out.pdb" : "out.cif", text);
            expect_atoms_read_back(out, r.pack.scene, x, y, z, 2e-5);
            const AtomTable t = read_atom_table(out);
            const AtomTable before = read_atom_table(input);
            // Residue 1 (odd) moved, residue 0 did not.
            const size_t a1 = r.pack.scene.types[r.pack.scene.molecules[0].type].atoms.size();
            EXPECT_NEAR(t.x[0] + t.origin[0], before.x[0] + before.origin[0], 2e-5) << what;
            EXPECT_NEAR(t.x[a1] + t.origin[0], before.x[a1] + before.origin[0] + 1.5, 1e-3) << what;
            EXPECT_NEAR(t.y[a1] + t.origin[1], before.y[a1] + before.origin[1] - 2.0, 1e-3) << what;
        }
    }
}

// A write that fails (here: the file size limit, as a full disk would) names the output, and
// neither the output nor a temporary is left; the same for a .gz output.
TEST(OutputBatch, AFailedWriteNamesThePathAndLeavesNothing) {
    SmallPacking p("");
    const PackRun& r = p.run;
    rlimit old{};
    ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old), 0);
    auto old_handler = std::signal(SIGXFSZ, SIG_IGN); // write() then fails with EFBIG
    rlimit small = old;
    small.rlim_cur = 64 * 1024;
    ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &small), 0);
    for (const std::string name : {"big.cif", "big.cif.gz", "big.pdb"}) {
        const std::string path = p.dir.file(name);
        std::string message;
        try {
            OutputBatch batch(true, WriteSettings{2, 100});
            if (name == "big.pdb")
                batch.add_stream(path, [&](std::FILE* f) {
                    FileSink sink(f);
                    r.write(sink, batch.write_settings());
                });
            else
                batch.add_scene_mmcif(path, r.pack.scene, r.title, r.fx.data(), r.fy.data(), r.fz.data());
            batch.publish();
        } catch (const std::runtime_error& e) {
            message = e.what();
        }
        EXPECT_NE(message.find(path + ": write failed"), std::string::npos) << name << ": '" << message << "'";
        EXPECT_FALSE(fs::exists(path)) << name;
    }
    setrlimit(RLIMIT_FSIZE, &old);
    std::signal(SIGXFSZ, old_handler);
    for (const auto& entry : fs::directory_iterator(p.dir.path))
        EXPECT_NE(entry.path().filename().string()[0], '.') << "a temporary was left: " << entry.path();
}

} // namespace
} // namespace declash::test

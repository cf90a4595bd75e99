// GROMACS output (io/gromacs.hpp) on small synthetic residues: the rtp reader, pdb2gmx-style
// generation counted by hand, graph matching of a shuffled structure, the refusals, the .gro
// line format and its wrap at 100,000.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "declash/io/gromacs.hpp"
#include "declash/io/output_files.hpp"

namespace declash {
namespace {

// Ethanol-like CH3-CH2-OH with CHARMM-style bondedtypes (all dihedrals kept).
const char* const rtp_text = R"([ bondedtypes ]
; bonds angles dihedrals impropers all_dihedrals nrexcl HH14 RemoveDih
     1       5          9        2        1           3      1     0

[ ETOH ]
 [ atoms ]
    C1   CT3  -0.27  0
    H11  HA3   0.09  1
    H12  HA3   0.09  2
    H13  HA3   0.09  3
    C2   CT2   0.05  4
    H21  HA2   0.09  5
    H22  HA2   0.09  6
    O    OH1  -0.66  7
    HO   H     0.43  8
 [ bonds ]
    C1 H11
    C1 H12
    C1 H13
    C1 C2
    C2 H21
    C2 H22
    C2 O
    O  HO
)";

struct Files {
    std::string dir, rtp, atp;
    Files() {
        dir = (std::filesystem::temp_directory_path() / ("declash_gmx_" + std::to_string(::getpid()))).string();
        std::filesystem::create_directories(dir);
        rtp = dir + "/test.rtp";
        atp = dir + "/atomtypes.atp";
        std::ofstream(rtp) << rtp_text;
        std::ofstream(atp) << "CT3 12.011\nCT2 12.011\nHA3 1.008\nHA2 1.008\nOH1 15.999 ; hydroxyl O\nH 1.008\n";
    }
    ~Files() { std::filesystem::remove_all(dir); }
};

TEST(Gromacs, RtpAndGeneratedTermsCountedByHand) {
    Files f;
    const RtpFile rtp = read_rtp(f.rtp, read_atomtype_masses(f.atp));
    ASSERT_EQ(rtp.residues.count("ETOH"), 1u);
    EXPECT_EQ(rtp.types.angle, 5);
    EXPECT_EQ(rtp.types.dihedral, 9);
    const RtpResidue& r = rtp.residues.at("ETOH");
    ASSERT_EQ(r.atoms.size(), 9u);
    EXPECT_EQ(r.elements[0], "C");
    EXPECT_EQ(r.elements[7], "O");
    MoleculeTypeCounts c;
    const std::string text = format_moleculetype(r, rtp.types, &c);
    EXPECT_EQ(c.bonds, 8u);
    // Angles: C1 has 4 neighbours (6), C2 4 (6), O 2 (1).
    EXPECT_EQ(c.angles, 13u);
    // Dihedrals: about C1-C2 3 x 3 = 9, about C2-O 3 x 1 = 3; pairs the same 12 (no ring).
    EXPECT_EQ(c.dihedrals, 12u);
    EXPECT_EQ(c.pairs, 12u);
    EXPECT_NEAR(c.charge, 0.0, 1e-12);
    EXPECT_NE(text.find("ETOH  3"), std::string::npos);
}

TEST(Gromacs, MatchesAShuffledStructureByItsBonds) {
    Files f;
    const RtpFile rtp = read_rtp(f.rtp, read_atomtype_masses(f.atp));
    const RtpResidue& r = rtp.residues.at("ETOH");
    // The structure's order: HO, O, C2, H21, C1, H11, H22, H12, H13 (other names: matched by bonds).
    const std::vector<std::string> el = {"H", "O", "C", "H", "C", "H", "H", "H", "H"};
    std::vector<std::vector<uint32_t>> bonds(9);
    auto bond = [&](uint32_t a, uint32_t b) { bonds[a].push_back(b); };
    bond(0, 1); bond(1, 2); bond(2, 3); bond(2, 6); bond(2, 4); bond(4, 5); bond(4, 7); bond(4, 8);
    const std::vector<uint32_t> order = match_to_rtp(r, el, bonds, "test");
    ASSERT_EQ(order.size(), 9u);
    EXPECT_EQ(order[0], 4u); // C1
    EXPECT_EQ(order[4], 2u); // C2
    EXPECT_EQ(order[7], 1u); // O
    EXPECT_EQ(order[8], 0u); // HO
    for (int h : {1, 2, 3}) EXPECT_TRUE(order[h] == 5 || order[h] == 7 || order[h] == 8);
    // A missing bond or another element is refused.
    bonds[0].clear();
    EXPECT_THROW(match_to_rtp(r, el, bonds, "test"), std::runtime_error);
    bonds[0] = {1};
    std::vector<std::string> other = el;
    other[1] = "N";
    EXPECT_THROW(match_to_rtp(r, other, bonds, "test"), std::runtime_error);
}

TEST(Gromacs, RefusesWhatItCannotWrite) {
    Files f;
    const auto masses = read_atomtype_masses(f.atp);
    std::ofstream(f.rtp) << "[ X ]\n [ atoms ]\n A CT3 0 0\n [ bonds ]\n A -C\n";
    EXPECT_THROW(read_rtp(f.rtp, masses), std::runtime_error); // a neighbouring residue
    std::ofstream(f.rtp) << "[ X ]\n [ atoms ]\n A UNKNOWN 0 0\n";
    EXPECT_THROW(read_rtp(f.rtp, masses), std::runtime_error); // no element for the type
    std::ofstream(f.rtp) << "[ bondedtypes ]\n 1 1 1 1 0 3 1 0\n[ X ]\n [ atoms ]\n A CT3 0 0\n";
    const RtpFile rtp = read_rtp(f.rtp, masses);
    EXPECT_THROW(format_moleculetype(rtp.residues.at("X"), rtp.types), std::runtime_error); // all_dihedrals 0
}

TEST(Gromacs, GroLinesWrapAtOneHundredThousand) {
    const std::vector<GromacsSpecies> species = {{"SOL", "SOL", {"OW", "HW1", "HW2"}, {0, 1, 2}},
                                                 {"NA", "NA", {"NA"}, {0}}};
    std::vector<uint32_t> of(100001, 1), offset(100001);
    of[0] = 0;
    std::vector<double> x, y, z;
    for (uint32_t m = 0; m < of.size(); ++m) {
        offset[m] = uint32_t(x.size());
        for (size_t a = 0; a < species[of[m]].names.size(); ++a) {
            x.push_back(round_to_gro(12.3456 + double(a)));
            y.push_back(-1.0);
            z.push_back(0.004);
        }
    }
    const double box[3] = {10, 20, 30};
    WriteSettings settings;
    settings.chunk_atoms = 1000;
    const std::string text = render_text([&](std::FILE* out) {
        write_gro(out, species, of, offset, x.data(), y.data(), z.data(), box, "title", settings);
    });
    EXPECT_EQ(text.substr(0, 12), "title\n100003");
    EXPECT_NE(text.find("\n    1SOL     OW    1   1.235  -0.100   0.000\n    1SOL    HW1    2   1.335"), std::string::npos);
    // Molecule 100,000 (atom 100,002) and 100,001 (atom 100,003): numbers modulo 100,000.
    EXPECT_NE(text.find("\n    0NA      NA    2   1.235  -0.100   0.000\n    1NA      NA    3"), std::string::npos);
    EXPECT_EQ(text.substr(text.size() - 31), "   1.00000   2.00000   3.00000\n");
}

} // namespace
} // namespace declash

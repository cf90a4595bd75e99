// Packmol's input language and structure files (see pack.hpp). The keyword set is Packmol's
// (its getinp.f90 and user guide): every keyword it accepts is accepted here; tuning keywords
// of its optimiser are mapped or ignored with a note; anything else is an error with its line.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <fmt/format.h>

#include "declash/io/pack_input.hpp"
#include "declash/engine/unit_cell.hpp"

namespace declash {

PackInputError::PackInputError(int l, const std::string& message)
    : std::runtime_error(l > 0 ? fmt::format("line {}: {}", l, message) : message), line(l) {}

namespace {

std::string lower(std::string s) {
    for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

struct Line {
    int number = 0;
    std::vector<std::string> words; // words[0] lower-cased
};

double number_at(const Line& l, size_t i, const char* what) {
    if (i >= l.words.size())
        throw PackInputError(l.number, fmt::format("'{}' needs {} (missing a number)", l.words[0], what));
    const std::string& w = l.words[i];
    // Fortran input also writes exponents as d (1.d0).
    std::string t = w;
    // Packmol reads numbers with Fortran's list-directed read, which ends a value at a comma:
    // `inside box -58.7 -44.9 -59.4, 58.7 44.9 59.4` (as MolSimToolkit writes it) is read.
    if (t.size() > 1 && t.back() == ',') t.pop_back();
    for (char& c : t)
        if (c == 'd' || c == 'D') c = 'e';
    size_t used = 0;
    double v = 0;
    try {
        v = std::stod(t, &used);
    } catch (...) {
        used = 0;
    }
    if (used != t.size() || !std::isfinite(v))
        throw PackInputError(l.number, fmt::format("'{}': '{}' is not a number", l.words[0], w));
    return v;
}

int64_t integer_at(const Line& l, size_t i, const char* what) {
    const double v = number_at(l, i, what);
    if (v != std::floor(v) || std::abs(v) > 9e15)
        throw PackInputError(l.number, fmt::format("'{}': '{}' is not an integer", l.words[0], l.words[i]));
    return int64_t(v);
}

void expect_words(const Line& l, size_t at_least, const char* usage) {
    if (l.words.size() < at_least)
        throw PackInputError(l.number, fmt::format("'{}' is incomplete; usage: {}", l.words[0], usage));
}

// Keywords of Packmol's optimiser that declash accepts without using (a note each).
const std::set<std::string> ignored_tuning = {
    "movefrac", "movebadrandom", "disable_movebad", "discale", "sidemax", "fbins", "maxmove",
    "nloop0", "randominitialpoint", "chkgrad", "iprint1",
    "iprint2", "packall", "use_short_tol", "short_tol_dist", "short_tol_scale", "fscale",
    "short_radius", "short_radius_scale", "writecrd",
    // Packmol.jl's names for its own optimiser's settings (radscale is its discale).
    "radscale", "stall_tolerance", "max_random_init", "adjust_constraints_on_init",
    "optimization_print_level", "iprint3"};

// The note for an accepted optimiser keyword.
std::string tuning_note(const std::string& k) {
    if (k == "disable_movebad")
        return "'disable_movebad' turns off Packmol's move-bad heuristic (moving its worst molecules next to good ones); "
               "declash has no such heuristic (its pose trials, jumps included, stay on): nothing changes";
    if (k == "radscale" || k == "stall_tolerance" || k == "max_random_init" || k == "adjust_constraints_on_init" ||
        k == "optimization_print_level" || k == "iprint3")
        return fmt::format("'{}' tunes Packmol.jl's optimiser; declash has none to tune: ignored", k);
    return fmt::format("'{}' tunes Packmol's optimiser; declash has none to tune: ignored", k);
}

// Parses one constraint line (inside/outside/over/above/below) into c; `file` gets the mesh
// file of a surface (empty for other shapes).
Constraint parse_constraint(const Line& l, std::string& file) {
    Constraint c;
    file.clear();
    const std::string& kind = l.words[0];
    if (l.words.size() < 2) throw PackInputError(l.number, fmt::format("'{}' needs a shape", kind));
    const std::string shape = lower(l.words[1]);
    auto read = [&](int n, const char* usage) {
        expect_words(l, size_t(2 + n), usage);
        for (int k = 0; k < n; ++k) c.p[k] = number_at(l, size_t(2 + k), usage);
    };
    if (kind == "inside" || kind == "outside") {
        c.outside = kind == "outside";
        if (shape == "box") {
            c.shape = ConstraintShape::box;
            read(6, "inside|outside box xmin ymin zmin xmax ymax zmax");
            for (int k = 0; k < 3; ++k)
                if (!(c.p[3 + k] > c.p[k]))
                    throw PackInputError(l.number, "the box is empty: every max must exceed its min");
        } else if (shape == "cube") {
            c.shape = ConstraintShape::cube;
            read(4, "inside|outside cube xmin ymin zmin side");
            if (!(c.p[3] > 0)) throw PackInputError(l.number, "the cube's side must be positive");
        } else if (shape == "sphere") {
            c.shape = ConstraintShape::sphere;
            read(4, "inside|outside sphere x y z radius");
            if (!(c.p[3] > 0)) throw PackInputError(l.number, "the sphere's radius must be positive");
        } else if (shape == "ellipsoid") {
            c.shape = ConstraintShape::ellipsoid;
            read(7, "inside|outside ellipsoid x y z a b c d");
            if (!(c.p[3] != 0 && c.p[4] != 0 && c.p[5] != 0 && c.p[6] > 0))
                throw PackInputError(l.number, "the ellipsoid's axes must be non-zero and its size d positive");
        } else if (shape == "cylinder") {
            c.shape = ConstraintShape::cylinder;
            read(8, "inside|outside cylinder x y z vx vy vz radius length");
            const double n = std::sqrt(c.p[3] * c.p[3] + c.p[4] * c.p[4] + c.p[5] * c.p[5]);
            if (n < 1e-5) throw PackInputError(l.number, "the cylinder's direction vector cannot be zero");
            for (int k = 3; k < 6; ++k) c.p[k] /= n;
            if (!(c.p[6] > 0) || !(c.p[7] > 0))
                throw PackInputError(l.number, "the cylinder's radius and length must be positive");
        } else if (shape == "surface") {
            // Packmol.jl's spelling, its file a closed triangle mesh here (surface_read.hpp).
            c.shape = ConstraintShape::surface;
            expect_words(l, 3, "inside|outside surface FILE [offset]");
            file = l.words[2];
            if (l.words.size() > 3) c.p[0] = number_at(l, 3, "inside|outside surface FILE [offset]");
            if (l.words.size() > 4) throw PackInputError(l.number, fmt::format("too many words for '{} surface FILE [offset]'", kind));
            return c;
        } else {
            throw PackInputError(l.number, fmt::format("unknown shape '{}' (box, cube, sphere, ellipsoid, cylinder or surface)", l.words[1]));
        }
        if (l.words.size() > size_t(2 + (shape == "box" ? 6 : shape == "cube" || shape == "sphere" ? 4 : shape == "ellipsoid" ? 7 : 8)))
            throw PackInputError(l.number, fmt::format("too many numbers for '{} {}'", kind, shape));
        return c;
    }
    // over / above / below plane a b c d
    if (shape != "plane") {
        if (shape == "xygauss")
            throw PackInputError(l.number, "the xygauss surface is not supported by declash");
        throw PackInputError(l.number, fmt::format("unknown surface '{}' (plane)", l.words[1]));
    }
    c.shape = ConstraintShape::plane;
    c.outside = kind == "below";
    read(4, "over|above|below plane a b c d");
    if (l.words.size() > 6) throw PackInputError(l.number, "too many numbers for a plane");
    if (c.p[0] == 0 && c.p[1] == 0 && c.p[2] == 0)
        throw PackInputError(l.number, "the plane's normal (a b c) cannot be zero");
    return c;
}

} // namespace

PackInput parse_pack_input(const std::string& text) {
    std::vector<Line> lines;
    {
        std::istringstream in(text);
        std::string raw;
        int number = 0;
        while (std::getline(in, raw)) {
            ++number;
            const size_t hash = raw.find('#');
            if (hash != std::string::npos) raw.resize(hash);
            std::istringstream words(raw);
            Line l;
            l.number = number;
            std::string w;
            while (words >> w) l.words.push_back(w);
            if (l.words.empty()) continue;
            l.words[0] = lower(l.words[0]);
            lines.push_back(std::move(l));
        }
    }
    PackInput in;
    std::set<std::string> noted;
    auto note = [&](const std::string& key, const std::string& message) {
        if (noted.insert(key).second) in.notes.push_back(message);
    };
    PackStructure* s = nullptr;     // inside a structure block
    bool in_atoms = false;          // inside an atoms block
    std::vector<uint32_t> atoms;    // the current atoms block
    int atoms_line = 0;
    bool tolerance_seen = false, output_seen = false;
    int global_connect = -1;        // Packmol.jl's global `connect yes|no` (-1: not given)
    std::set<size_t> own_connect;   // structures with their own `connect` line
    for (const Line& l : lines) {
        const std::string& k = l.words[0];
        auto no_args = [&] {
            if (l.words.size() > 1) throw PackInputError(l.number, fmt::format("'{}' takes no value", k));
        };
        if (k == "structure") {
            if (s) throw PackInputError(l.number, "'structure' inside a structure block (missing 'end structure'?)");
            expect_words(l, 2, "structure FILE");
            in.structures.emplace_back();
            s = &in.structures.back();
            s->line = l.number;
            s->path = l.words[1];
            continue;
        }
        if (k == "end") {
            const std::string what = l.words.size() > 1 ? lower(l.words[1]) : "";
            if (what == "structure") {
                if (!s) throw PackInputError(l.number, "'end structure' without 'structure'");
                if (in_atoms) throw PackInputError(l.number, fmt::format("'atoms' block of line {} is not closed by 'end atoms'", atoms_line));
                s = nullptr;
            } else if (what == "atoms") {
                if (!in_atoms) throw PackInputError(l.number, "'end atoms' without 'atoms'");
                in_atoms = false;
            } else if (what == "repeat") {
                throw PackInputError(l.number, "'end repeat' (Packmol.jl's polymers of fragments) is not supported: declash "
                                               "turns one molecule about its 'rotatable' bonds");
            } else {
                throw PackInputError(l.number, "'end' must be 'end structure' or 'end atoms'");
            }
            continue;
        }
        if (s) {
            // ---- keywords of a structure block ----
            if (k == "number") {
                expect_words(l, 2, "number N");
                const int64_t n = integer_at(l, 1, "a count");
                if (n < 1) throw PackInputError(l.number, fmt::format("'number' must be at least 1 (got {})", n));
                s->number = uint64_t(n);
                s->number_given = true;
            } else if (k == "molarity") {
                expect_words(l, 2, "molarity M (mol/L)");
                s->molarity = number_at(l, 1, "a concentration in mol/L");
                if (!(s->molarity > 0) || s->molarity > 100)
                    throw PackInputError(l.number, fmt::format("'molarity' must be above 0 and at most 100 mol/L (got {:g})", s->molarity));
                s->molarity_line = l.number;
            } else if (k == "charge") {
                expect_words(l, 2, "charge Q (e per molecule)");
                s->charge = number_at(l, 1, "a charge in e");
                if (std::abs(s->charge) > 1000)
                    throw PackInputError(l.number, fmt::format("'charge' {:g} e per molecule is not plausible", s->charge));
            } else if (k == "fixed") {
                expect_words(l, 7, "fixed x y z a b g (Å and radians)");
                for (int i = 0; i < 6; ++i) s->fixed_pose[i] = number_at(l, size_t(1 + i), "x y z a b g");
                s->fixed = true;
            } else if (k == "center" || k == "centerofmass") {
                no_args();
                s->center = true;
            } else if (k == "atoms") {
                if (in_atoms) throw PackInputError(l.number, "'atoms' inside an atoms block (missing 'end atoms'?)");
                expect_words(l, 2, "atoms I J ... (1-based atom indices in the file)");
                atoms.clear();
                for (size_t i = 1; i < l.words.size(); ++i) {
                    const int64_t a = integer_at(l, i, "atom indices");
                    if (a < 1) throw PackInputError(l.number, "atom indices start at 1");
                    atoms.push_back(uint32_t(a - 1));
                }
                in_atoms = true;
                atoms_line = l.number;
            } else if (k == "inside" || k == "outside" || k == "over" || k == "above" || k == "below") {
                std::string file;
                s->constraints.push_back({parse_constraint(l, file), in_atoms ? atoms : std::vector<uint32_t>{}});
                s->constraint_lines.push_back(l.number);
                s->constraint_files.push_back(file);
            } else if (k == "within" || (k == "not" && l.words.size() > 1 && lower(l.words[1]) == "within")) {
                throw PackInputError(l.number, "'within surface' / 'not within surface' (Packmol.jl's band about a surface "
                                               "of points) is not supported by declash; 'inside surface' and 'outside "
                                               "surface' with a closed mesh are");
            } else if (k == "constrain_rotation") {
                expect_words(l, 4, "constrain_rotation x|y|z CENTRE HALF_WIDTH (degrees)");
                const std::string axis = lower(l.words[1]);
                const int a = axis == "x" ? 0 : axis == "y" ? 1 : axis == "z" ? 2 : -1;
                if (a < 0) throw PackInputError(l.number, "constrain_rotation needs an axis: x, y or z");
                s->rotation_constrained[a] = true;
                s->rotation_bounds[a][0] = number_at(l, 2, "the centre angle");
                s->rotation_bounds[a][1] = std::abs(number_at(l, 3, "the half width"));
            } else if (k == "radius") {
                expect_words(l, 2, "radius R");
                s->radius = number_at(l, 1, "a radius");
                if (!(s->radius > 0)) throw PackInputError(l.number, "'radius' must be positive");
            } else if (k == "resnumbers") {
                expect_words(l, 2, "resnumbers 0|1|2|3");
                const int64_t r = integer_at(l, 1, "0, 1, 2 or 3");
                if (r < 0 || r > 3) throw PackInputError(l.number, "'resnumbers' must be 0, 1, 2 or 3");
                s->resnumbers = int(r);
            } else if (k == "chain") {
                expect_words(l, 2, "chain C");
                s->chain = l.words[1][0];
            } else if (k == "changechains") {
                no_args();
                s->changechains = true;
            } else if (k == "segid") {
                expect_words(l, 2, "segid NAME");
                s->segid = l.words[1];
                note("segid", "segid is kept only for CHARMM .crd output, which declash does not write: ignored");
            } else if (k == "connect") {
                expect_words(l, 2, "connect yes|no");
                s->connect = lower(l.words[1]) != "no";
                own_connect.insert(in.structures.size() - 1);
            } else if (k == "restart_from" || k == "restart_to") {
                expect_words(l, 2, "restart_from FILE / restart_to FILE");
                std::string& path = k == "restart_from" ? s->restart_from : s->restart_to;
                if (!path.empty()) throw PackInputError(l.number, fmt::format("'{}' is given twice for this structure", k));
                path = l.words[1];
                (k == "restart_from" ? s->restart_from_line : s->restart_to_line) = l.number;
            } else if (k == "rotatable") {
                if (l.words.size() < 3 || l.words.size() % 2 == 0)
                    throw PackInputError(l.number, "rotatable I J [I J ...]: pairs of bonded atoms (1-based indices in the file)");
                for (size_t i = 1; i + 1 < l.words.size(); i += 2) {
                    const int64_t a = integer_at(l, i, "atom indices"), b = integer_at(l, i + 1, "atom indices");
                    if (a < 1 || b < 1) throw PackInputError(l.number, "atom indices start at 1");
                    if (a == b) throw PackInputError(l.number, fmt::format("rotatable {} {}: a bond needs two atoms", a, b));
                    s->rotatable.emplace_back(uint32_t(a - 1), uint32_t(b - 1));
                }
                if (!s->rotatable_line) s->rotatable_line = l.number;
            } else if (k == "bond_distance") {
                expect_words(l, 2, "bond_distance D (Å)");
                s->bond_distance = number_at(l, 1, "a distance");
                if (!(s->bond_distance > 0) || s->bond_distance > 5)
                    throw PackInputError(l.number, fmt::format("'bond_distance' must be above 0 and at most 5 Å (got {:g})", s->bond_distance));
            } else if (k == "conformers") {
                expect_words(l, 2, "conformers N");
                const int64_t n = integer_at(l, 1, "a count");
                if (n < 1 || n > 10000) throw PackInputError(l.number, fmt::format("'conformers' must be 1 to 10000 (got {})", n));
                s->conformers = uint32_t(n);
            } else if (k == "fragment" || k == "link" || k == "repeat" || k == "cyclic") {
                throw PackInputError(l.number, fmt::format("'{}' (Packmol.jl's polymers of fragments) is not supported: declash "
                                                           "turns one molecule about its 'rotatable' bonds", k));
            } else if (k == "nloop" || k == "maxit" || ignored_tuning.count(k)) {
                note(k, tuning_note(k));
            } else {
                throw PackInputError(l.number, fmt::format("unknown keyword '{}' in a structure block", l.words[0]));
            }
            if (in_atoms && k != "atoms" && k != "inside" && k != "outside" && k != "over" &&
                k != "above" && k != "below" && k != "radius" && k != "fscale" && k != "short_radius" &&
                k != "short_radius_scale")
                throw PackInputError(l.number, fmt::format("'{}' cannot be inside an atoms block", k));
            continue;
        }
        // ---- global keywords ----
        if (k == "tolerance") {
            expect_words(l, 2, "tolerance DISTANCE");
            in.tolerance = number_at(l, 1, "a distance");
            if (!(in.tolerance > 0) || in.tolerance > 100)
                throw PackInputError(l.number, "'tolerance' must be between 0 and 100 Å");
            tolerance_seen = true;
        } else if (k == "precision") {
            expect_words(l, 2, "precision P");
            in.precision = number_at(l, 1, "a number");
            if (!(in.precision > 0)) throw PackInputError(l.number, "'precision' must be positive");
        } else if (k == "seed") {
            expect_words(l, 2, "seed N (-1: from the clock)");
            const int64_t v = integer_at(l, 1, "an integer");
            in.seed_from_clock = v == -1;
            in.seed = uint64_t(v);
        } else if (k == "output") {
            expect_words(l, 2, "output FILE");
            in.output = l.words[1];
            output_seen = true;
        } else if (k == "filetype") {
            expect_words(l, 2, "filetype pdb|xyz|tinker|mmcif");
            const std::string t = lower(l.words[1]);
            if (t != "pdb" && t != "xyz" && t != "tinker" && t != "mmcif" && t != "cif")
                throw PackInputError(l.number, fmt::format("filetype '{}' is not supported (pdb, xyz, tinker or mmcif)", l.words[1]));
            in.filetype = t == "cif" ? "mmcif" : t == "tinker" ? "xyz" : t;
            in.filetype_given = true;
            if (t == "tinker") note("tinker", "filetype tinker is read and written as plain xyz");
        } else if (k == "unitcell" || (k == "pbc" && l.words.size() >= 2 &&
                                         (lower(l.words[1]) == "dodecahedron" || lower(l.words[1]) == "octahedron"))) {
            if (in.periodic)
                throw PackInputError(l.number, "the periodic cell is given twice ('pbc' or 'unitcell')");
            const double zero[3] = {0, 0, 0};
            PeriodicBox cell;
            try {
                if (k == "unitcell") {
                    if (l.words.size() != 7)
                        throw PackInputError(l.number, "'unitcell' takes 6 numbers: a b c alpha beta gamma (Å, degrees)");
                    double v[6];
                    for (int a = 0; a < 6; ++a) v[a] = number_at(l, size_t(1 + a), "cell lengths and angles");
                    cell = triclinic_cell(zero, v[0], v[1], v[2], v[3], v[4], v[5]);
                } else {
                    const std::string shape = lower(l.words[1]);
                    if (l.words.size() != 3)
                        throw PackInputError(l.number, fmt::format("'pbc {}' takes 1 number: the distance between periodic images (Å)", shape));
                    const double d = number_at(l, 2, "image distance");
                    cell = shape == "dodecahedron" ? dodecahedron_cell(zero, d) : octahedron_cell(zero, d);
                }
            } catch (const std::invalid_argument& e) {
                throw PackInputError(l.number, e.what());
            }
            // Centred at the origin: origin = -(a + b + c) / 2 of the reduced cell.
            double lo[3];
            for (int a = 0; a < 3; ++a) lo[a] = -0.5 * (cell.h[0][a] + cell.h[1][a] + cell.h[2][a]);
            in.cell = cell_from_vectors(lo, cell.h);
            in.cell_keyword.clear();
            for (const std::string& w : l.words) in.cell_keyword += (in.cell_keyword.empty() ? "" : " ") + w;
            for (int a = 0; a < 3; ++a) {
                in.pbc_lo[a] = lo[a];
                in.pbc_hi[a] = lo[a] + in.cell.h[a][a];
            }
            in.periodic = true;
        } else if (k == "pbc") {
            expect_words(l, 4, "pbc LX LY LZ  or  pbc XMIN YMIN ZMIN XMAX YMAX ZMAX");
            if (in.periodic)
                throw PackInputError(l.number, "the periodic cell is given twice ('pbc' or 'unitcell')");
            if (l.words.size() == 4) {
                for (int a = 0; a < 3; ++a) in.pbc_hi[a] = number_at(l, size_t(1 + a), "box lengths");
            } else if (l.words.size() == 7) {
                for (int a = 0; a < 3; ++a) {
                    in.pbc_lo[a] = number_at(l, size_t(1 + a), "box corners");
                    in.pbc_hi[a] = number_at(l, size_t(4 + a), "box corners");
                }
            } else {
                throw PackInputError(l.number, "'pbc' takes 3 numbers (lengths) or 6 (min and max corners)");
            }
            for (int a = 0; a < 3; ++a)
                if (!(in.pbc_hi[a] > in.pbc_lo[a]))
                    throw PackInputError(l.number, "the periodic box must have a positive length on every axis");
            in.periodic = true;
        } else if (k == "avoid_overlap") {
            expect_words(l, 2, "avoid_overlap yes|no");
            in.avoid_overlap = lower(l.words[1]) != "no";
        } else if (k == "add_box_sides") {
            in.add_box_sides = true;
            if (l.words.size() > 1) in.add_box_sides_fix = number_at(l, 1, "a length");
        } else if (k == "add_amber_ter") {
            // Packmol: no value; Packmol.jl: `add_amber_ter true|false`.
            if (l.words.size() > 2) throw PackInputError(l.number, "'add_amber_ter' takes no value, or yes|no|true|false");
            const std::string v = l.words.size() > 1 ? lower(l.words[1]) : "yes";
            if (v != "yes" && v != "true" && v != "no" && v != "false")
                throw PackInputError(l.number, fmt::format("'add_amber_ter {}': the value is yes, no, true or false", l.words[1]));
            in.add_amber_ter = v == "yes" || v == "true";
        } else if (k == "amber_ter_preserve") {
            no_args();
            in.amber_ter_preserve = true;
        } else if (k == "hexadecimal_indices") {
            no_args();
            in.hexadecimal_indices = true;
        } else if (k == "ignore_conect") {
            no_args();
            in.ignore_conect = true;
        } else if (k == "non_standard_conect") {
            no_args();
            in.non_standard_conect = true;
        } else if (k == "nloop" || k == "maxit") {
            expect_words(l, 2, "nloop N / maxit N");
            const int64_t v = integer_at(l, 1, "an integer");
            if (v < 1) throw PackInputError(l.number, fmt::format("'{}' must be at least 1", k));
            (k == "nloop" ? in.nloop : in.maxit) = v;
        } else if (k == "restart_from" || k == "restart_to") {
            expect_words(l, 2, "restart_from FILE / restart_to FILE");
            std::string& path = k == "restart_from" ? in.restart_from : in.restart_to;
            if (!path.empty())
                throw PackInputError(l.number, fmt::format("'{}' is given twice for the whole system", k));
            path = l.words[1];
            (k == "restart_from" ? in.restart_from_line : in.restart_to_line) = l.number;
        } else if (k == "check") {
            no_args();
            in.check = true;
        } else if (k == "writeout") {
            expect_words(l, 2, "writeout N (solver iterations)");
            in.writeout = integer_at(l, 1, "an integer");
            if (in.writeout < 1) throw PackInputError(l.number, "'writeout' must be at least 1 (iterations)");
        } else if (k == "writebad") {
            no_args();
            in.writebad = true;
        } else if (k == "connect") {
            // Packmol.jl's global form: the default of every structure without its own `connect`.
            expect_words(l, 2, "connect yes|no");
            const std::string v = lower(l.words[1]);
            if (v != "yes" && v != "no")
                throw PackInputError(l.number, fmt::format("'connect {}': the value is yes or no", l.words[1]));
            global_connect = v == "yes";
        } else if (k == "use_compression") {
            throw PackInputError(l.number, "'use_compression' (Packmol.jl's packing at a fraction of the density, then "
                                           "compressing in steps) is not supported: declash packs at the input's density "
                                           "from the start");
        } else if (k == "tolerance_precision" || k == "constraint_precision") {
            throw PackInputError(l.number, fmt::format("'{}' (Packmol.jl's split of Packmol's success threshold) is not "
                                                       "supported: declash's success test is Packmol's, set by 'precision' "
                                                       "(default 0.01)", k));
        } else if (k == "chain" || k == "changechains" || k == "resnumbers" ||
                   k == "segid" || k == "radius" || k == "number" || k == "fixed" ||
                   k == "molarity" || k == "charge" ||
                   k == "center" || k == "centerofmass" || k == "constrain_rotation" ||
                   k == "inside" || k == "outside" || k == "over" || k == "above" ||
                   k == "below" || k == "atoms") {
            throw PackInputError(l.number, fmt::format("'{}' belongs inside a structure block", l.words[0]));
        } else if (ignored_tuning.count(k)) {
            note(k, tuning_note(k));
        } else {
            throw PackInputError(l.number, fmt::format("unknown keyword '{}'", l.words[0]));
        }
    }
    if (s) throw PackInputError(s->line, "'structure' block is not closed by 'end structure'");
    if (global_connect >= 0)
        for (size_t i = 0; i < in.structures.size(); ++i)
            if (!own_connect.count(i)) in.structures[i].connect = global_connect == 1;
    if (in.structures.empty()) throw PackInputError(0, "the input has no 'structure' block");
    if (!tolerance_seen) note("tolerance", "no 'tolerance' given: 2.0 Å (Packmol's usual value)");
    if (!output_seen) throw PackInputError(0, "the input has no 'output' (or give -o)");
    if (in.writebad && in.writeout == 0) in.writeout = 10; // Packmol's default writeout
    if (in.nloop > 0 || in.maxit > 0)
        note("nloop", "nloop x maxit (Packmol's default nloop 200 per structure, maxit 20) caps declash's iterations");
    for (const PackStructure& st : in.structures) {
        if (st.fixed && st.number != 1)
            throw PackInputError(st.line, "a fixed structure must have 'number 1'");
        if (st.molarity > 0 && st.number_given)
            throw PackInputError(st.molarity_line, "give 'number' or 'molarity' for a structure, not both");
        if (st.molarity > 0 && st.fixed)
            throw PackInputError(st.molarity_line, "'molarity' cannot apply to a fixed structure");
        if (st.chain != '#' && st.changechains)
            throw PackInputError(st.line, "'chain' and 'changechains' cannot both be given for one structure");
        if (!st.fixed && st.constraints.empty() && !in.periodic)
            throw PackInputError(st.line, "this structure has no region (inside/outside/over/below ...) and there is no 'pbc' box: nothing bounds it");
        if (st.fixed && (st.rotation_constrained[0] || st.rotation_constrained[1] || st.rotation_constrained[2]))
            throw PackInputError(st.line, "'constrain_rotation' cannot apply to a fixed structure");
        if (st.fixed && (!st.restart_from.empty() || !st.restart_to.empty()))
            throw PackInputError(st.restart_from.empty() ? st.restart_to_line : st.restart_from_line,
                                 "restart files cannot be used for fixed molecules (as in Packmol)");
        if (!st.rotatable.empty() && st.fixed)
            throw PackInputError(st.rotatable_line, "'rotatable' cannot apply to a fixed structure (it keeps the file's conformer)");
        if (!st.rotatable.empty() && (st.rotation_constrained[0] || st.rotation_constrained[1] || st.rotation_constrained[2]))
            throw PackInputError(st.rotatable_line, "'rotatable' and 'constrain_rotation' cannot be combined: a flexible molecule's "
                                                    "orientation is not that of its file");
        if (!st.rotatable.empty() && (!st.restart_from.empty() || !st.restart_to.empty() || !in.restart_from.empty() || !in.restart_to.empty()))
            throw PackInputError(st.rotatable_line, "'rotatable' and restart files cannot be combined: a restart file holds one rigid pose per "
                                                    "molecule, not its conformer");
        if (!st.restart_from.empty() && !in.restart_from.empty())
            throw PackInputError(st.restart_from_line, fmt::format(
                "'restart_from' for this structure and for the whole system (line {}): give one", in.restart_from_line));
    }
    return in;
}

std::string resolve_pack_path(const std::string& path, const std::string& input_dir) {
    namespace fs = std::filesystem;
    std::error_code ec;
    if (fs::is_regular_file(path, ec)) return path;
    if (!input_dir.empty() && fs::path(path).is_relative()) {
        const fs::path p = fs::path(input_dir) / path;
        if (fs::is_regular_file(p, ec)) return p.string();
    }
    return "";
}

namespace {
std::string trim(const std::string& s) {
    const size_t a = s.find_first_not_of(" \t\r"), b = s.find_last_not_of(" \t\r");
    return a == std::string::npos ? "" : s.substr(a, b - a + 1);
}

// `text`, trimmed, read by `read` (std::stod, std::stol) to its last character; false when it is
// empty, unreadable, out of range or followed by anything else.
template <class T, class Read>
bool parse_whole(const std::string& text, T& v, Read read) {
    const std::string t = trim(text);
    if (t.empty()) return false;
    size_t used = 0;
    try {
        v = read(t, &used);
    } catch (...) {
        return false;
    }
    return used == t.size();
}

bool parse_double(const std::string& text, double& v) {
    return parse_whole(text, v, [](const std::string& t, size_t* used) { return std::stod(t, used); });
}

bool parse_int(const std::string& text, long& v) {
    return parse_whole(text, v, [](const std::string& t, size_t* used) { return std::stol(t, used); });
}

// Element from PDB columns 77-78, else the first letters of the atom name.
std::string element_of(const std::string& record) {
    std::string e = record.size() >= 78 ? trim(record.substr(76, 2)) : "";
    if (!e.empty() && std::isalpha(static_cast<unsigned char>(e[0]))) return e;
    const std::string name = trim(record.substr(12, 4));
    std::string letters;
    for (char c : name)
        if (std::isalpha(static_cast<unsigned char>(c))) letters += c;
    if (letters.empty()) return "X";
    // Two-letter elements common in packings.
    static const char* two[] = {"CL", "NA", "MG", "ZN", "FE", "CA", "BR", "LI", "CU", "MN"};
    const std::string up = lower(letters.substr(0, 2));
    for (const char* t : two)
        if (up == lower(t) && letters.size() >= 2 && name.size() <= 3 && record.substr(12, 1) != " ")
            return letters.substr(0, 2);
    return letters.substr(0, 1);
}

// The mmCIF writer's labels of a PDB record (see PackStructureFile), its residue number read.
void add_record_labels(PackStructureFile& s, const std::string& r, long residue_number) {
    s.residue_names.push_back(trim(r.substr(17, 4)));
    s.residue_numbers.push_back(int(residue_number));
    s.chains.push_back(trim(r.substr(21, 1)));
    s.altlocs.push_back(r[16] == ' ' ? '\0' : r[16]);
    s.insertion_codes.push_back(r[26]);
    s.hetatm.push_back(r.compare(0, 6, "HETATM") == 0);
    double v = 0;
    s.occupancy.push_back(parse_double(r.substr(54, 6), v) ? float(v) : 1.0f);
    s.b_factor.push_back(parse_double(r.substr(60, 6), v) ? float(v) : 0.0f);
    const char digit = r[78], sign = r[79];
    s.charges.push_back(digit >= '0' && digit <= '9' && (sign == '+' || sign == '-')
                            ? (signed char)((sign == '-' ? -1 : 1) * (digit - '0')) : (signed char)0);
}
} // namespace

std::string pack_structure_format(const std::string& path, const std::string& filetype) {
    std::string name = lower(std::filesystem::path(path).filename().string());
    if (name.size() > 3 && name.compare(name.size() - 3, 3, ".gz") == 0) name.resize(name.size() - 3);
    const std::string ext = std::filesystem::path(name).extension().string();
    if (ext == ".pdb" || ext == ".ent") return "pdb";
    if (ext == ".cif" || ext == ".mmcif") return "mmcif";
    if (ext == ".xyz") return "xyz";
    return filetype;
}

PackStructureFile read_pack_structure(const std::string& path, const std::string& filetype,
                                      int line, bool read_conect, bool non_standard_conect) {
    const std::string format = pack_structure_format(path, filetype);
    if (format == "mmcif") return read_pack_mmcif(path, line, read_conect);
    std::istringstream f(read_pack_structure_text(path, line));
    PackStructureFile s;
    s.path = path;
    s.format = format;
    std::string raw;
    int n = 0;
    const bool xyz = format == "xyz";
    if (xyz) {
        s.pdb = false;
        long count = -1;
        while (std::getline(f, raw)) {
            ++n;
            if (n == 1) {
                if (!parse_int(raw.substr(0, raw.find_first_of(" \t", raw.find_first_not_of(" \t"))), count) || count < 1)
                    throw PackInputError(line, fmt::format("'{}': the first line of an xyz file must be the atom count", path));
                continue;
            }
            if (n == 2) continue; // title
            if (long(s.x.size()) == count) break;
            std::istringstream w(raw);
            std::string el, xs, ys, zs;
            double v[3];
            if (!(w >> el >> xs >> ys >> zs) || !parse_double(xs, v[0]) || !parse_double(ys, v[1]) || !parse_double(zs, v[2]))
                throw PackInputError(line, fmt::format("'{}' line {}: expected 'element x y z'", path, n));
            s.names.push_back(el);
            s.elements.push_back(el);
            s.x.push_back(v[0]); s.y.push_back(v[1]); s.z.push_back(v[2]);
        }
        if (count < 0 || long(s.x.size()) != count)
            throw PackInputError(line, fmt::format("'{}' is truncated: it announces {} atoms and has {}", path, count, s.x.size()));
        s.residue_name = "MOL";
        s.conect.resize(s.x.size());
        s.ter_after.resize(s.x.size());
        const size_t atoms = s.x.size();
        s.residue_names.assign(atoms, s.residue_name);
        s.residue_numbers.assign(atoms, 1);
        s.chains.assign(atoms, "");
        s.altlocs.assign(atoms, '\0');
        s.insertion_codes.assign(atoms, ' ');
        s.hetatm.assign(atoms, 1);
        s.occupancy.assign(atoms, 1.0f);
        s.b_factor.assign(atoms, 0.0f);
        s.charges.assign(atoms, 0);
    } else {
        std::map<long, uint32_t> serial_to_atom;
        std::vector<std::pair<int, std::string>> conect_lines;
        long first_serial = -1;
        bool cell_seen = false;
        while (std::getline(f, raw)) {
            ++n;
            if (!raw.empty() && raw.back() == '\r') raw.pop_back();
            const std::string rec = raw.substr(0, 6);
            if (rec == "CRYST1" && s.x.empty() && !cell_seen && raw.size() >= 24) {
                cell_seen = true; // the first one counts
                try {
                    s.cell[0] = std::stod(raw.substr(6, 9));
                    s.cell[1] = std::stod(raw.substr(15, 9));
                    if (raw.size() >= 54) {
                        s.cell[2] = std::stod(raw.substr(24, 9));
                        s.cell_orthogonal = std::abs(std::stod(raw.substr(33, 7)) - 90) < 1e-3 &&
                                            std::abs(std::stod(raw.substr(40, 7)) - 90) < 1e-3 &&
                                            std::abs(std::stod(raw.substr(47, 7)) - 90) < 1e-3;
                    }
                } catch (...) {
                    s.cell[0] = s.cell[1] = s.cell[2] = 0;
                    s.cell_orthogonal = false;
                }
            }
            if (rec.rfind("ATOM", 0) == 0 || rec == "HETATM") {
                std::string r = raw;
                if (r.size() < 80) r.resize(80, ' ');
                double v[3];
                if (raw.size() < 54 || !parse_double(r.substr(30, 8), v[0]) ||
                    !parse_double(r.substr(38, 8), v[1]) || !parse_double(r.substr(46, 8), v[2]))
                    throw PackInputError(line, fmt::format("'{}' line {}: no coordinates in columns 31-54 (not standard PDB)", path, n));
                if (!std::isfinite(v[0]) || !std::isfinite(v[1]) || !std::isfinite(v[2]))
                    throw PackInputError(line, fmt::format("'{}' line {}: a coordinate is not finite", path, n));
                long serial = 0;
                if (parse_int(r.substr(6, 5), serial)) {
                    if (first_serial < 0) first_serial = serial;
                    serial_to_atom.emplace(serial, uint32_t(s.x.size()));
                }
                long resnum = 1;
                if (!parse_int(r.substr(22, 4), resnum)) resnum = 1;
                if (s.x.empty()) {
                    s.first_residue = int(resnum);
                    s.residue_name = trim(r.substr(17, 4));
                }
                s.last_residue = int(resnum);
                add_record_labels(s, r, resnum);
                s.records.push_back(r);
                s.names.push_back(trim(r.substr(12, 4)));
                s.elements.push_back(element_of(r));
                s.x.push_back(v[0]); s.y.push_back(v[1]); s.z.push_back(v[2]);
                s.ter_after.emplace_back();
            } else if (rec.rfind("TER", 0) == 0) {
                if (!s.ter_after.empty()) s.ter_after.back() = "TER";
            } else if (rec == "CONECT") {
                conect_lines.emplace_back(n, raw);
            } else if (rec == "END" || rec.rfind("END ", 0) == 0 || trim(rec) == "END") {
                break;
            }
        }
        s.conect.resize(s.x.size());
        if (read_conect) {
            for (const auto& [ln, text] : conect_lines) {
                // Standard PDB: the atom in columns 7-11, bonded atoms in 12-16, 17-21, 22-26,
                // 27-31. non_standard_conect (Packmol 21's option): the numbers after CONECT
                // separated by spaces, any width and any count.
                std::vector<std::string> fields;
                if (non_standard_conect) {
                    std::istringstream words(text.substr(6));
                    std::string w;
                    while (words >> w) fields.push_back(w);
                } else {
                    std::string t = text;
                    if (t.size() < 31) t.resize(31, ' ');
                    fields.push_back(t.substr(6, 5));
                    for (size_t c = 11; c + 5 <= t.size(); c += 5) {
                        if (trim(t.substr(c, 5)).empty()) continue;
                        fields.push_back(t.substr(c, 5));
                        if (c >= 26) break; // at most four bonded atoms
                    }
                }
                long a = 0;
                if (fields.empty() || !parse_int(fields[0], a))
                    throw PackInputError(line, fmt::format("'{}' line {}: cannot read the atom of a CONECT record{}", path, ln,
                                                           non_standard_conect ? "" : " (columns 7-11; non_standard_conect reads numbers separated by spaces)"));
                const auto ia = serial_to_atom.find(a);
                if (ia == serial_to_atom.end())
                    throw PackInputError(line, fmt::format("'{}' line {}: CONECT names atom {}, which the file does not have", path, ln, a));
                for (size_t k = 1; k < fields.size(); ++k) {
                    long b = 0;
                    if (!parse_int(fields[k], b))
                        throw PackInputError(line, fmt::format("'{}' line {}: cannot read a bonded atom of a CONECT record", path, ln));
                    const auto ib = serial_to_atom.find(b);
                    if (ib == serial_to_atom.end())
                        throw PackInputError(line, fmt::format("'{}' line {}: CONECT names atom {}, which the file does not have", path, ln, b));
                    s.conect[ia->second].push_back(ib->second);
                }
            }
        }
    }
    if (s.pdb) s.element_symbols = gemmi_pdb_elements(s.records);
    if (s.element_symbols.size() != s.x.size()) s.element_symbols = s.elements; // xyz, or gemmi could not
    if (s.x.empty()) {
        const bool by_filetype = pack_structure_format(path, "").empty();
        throw PackInputError(line, fmt::format("the structure file '{}' has no atoms{}", path, by_filetype
            ? fmt::format(" (read as {}, the input's filetype: its extension is not .pdb/.ent, .cif/.mmcif or .xyz)",
                          format == "xyz" ? "xyz" : "PDB") : ""));
    }
    return s;
}

std::vector<PackRestartPose> read_pack_restart(const std::string& path, size_t molecules, int input_line) {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw PackInputError(input_line, fmt::format("cannot open the restart file '{}'", path));
    std::vector<PackRestartPose> poses;
    std::string raw;
    int n = 0;
    while (std::getline(f, raw)) {
        ++n;
        for (char& c : raw)
            if (c == ',' || c == '\t' || c == '\r') c = ' ';
        std::istringstream words(raw);
        std::vector<std::string> w;
        std::string word;
        while (words >> word) w.push_back(word);
        if (w.empty()) continue;
        if (w.size() != 6)
            throw PackInputError(input_line, fmt::format("restart file '{}' line {}: {} numbers, expected 6 (x y z beta gama teta)", path, n, w.size()));
        double v[6];
        for (int k = 0; k < 6; ++k) {
            std::string t = w[size_t(k)];
            for (char& c : t)
                if (c == 'd' || c == 'D') c = 'e';
            if (!parse_double(t, v[k]) || !std::isfinite(v[k]))
                throw PackInputError(input_line, fmt::format("restart file '{}' line {}: '{}' is not a finite number", path, n, w[size_t(k)]));
        }
        if (poses.size() == molecules)
            throw PackInputError(input_line, fmt::format("restart file '{}' has more than the {} molecules it is for (line {})", path, molecules, n));
        PackRestartPose p;
        p.centre[0] = v[0]; p.centre[1] = v[1]; p.centre[2] = v[2];
        p.beta = v[3]; p.gama = v[4]; p.teta = v[5];
        poses.push_back(p);
    }
    if (poses.size() != molecules)
        throw PackInputError(input_line, fmt::format("restart file '{}' has {} molecules, expected {}", path, poses.size(), molecules));
    return poses;
}

std::string format_pack_restart(const std::vector<PackRestartPose>& poses) {
    std::string out;
    out.reserve(poses.size() * 145);
    for (const PackRestartPose& p : poses)
        out += fmt::format(" {:23.16E} {:23.16E} {:23.16E} {:23.16E} {:23.16E} {:23.16E}\n", p.centre[0], p.centre[1],
                           p.centre[2], p.beta, p.gama, p.teta);
    return out;
}

std::vector<PackStructureFile> split_residues(const PackStructureFile& f) {
    std::vector<PackStructureFile> out;
    size_t begin = 0;
    const size_t n = f.x.size();
    while (begin < n) {
        const std::string key = f.records[begin].substr(17, 10);
        size_t end = begin + 1;
        while (end < n && f.records[end].substr(17, 10) == key) ++end;
        PackStructureFile r;
        r.path = f.path;
        r.pdb = true;
        r.residue_name = trim(f.records[begin].substr(17, 3));
        int number = 1;
        try { number = std::stoi(f.records[begin].substr(22, 4)); } catch (...) {}
        r.first_residue = r.last_residue = number;
        for (size_t a = begin; a < end; ++a) {
            r.records.push_back(f.records[a]);
            r.elements.push_back(f.elements[a]);
            r.names.push_back(f.names[a]);
            r.x.push_back(f.x[a]);
            r.y.push_back(f.y[a]);
            r.z.push_back(f.z[a]);
            std::vector<uint32_t> bonds;
            if (a < f.conect.size())
                for (uint32_t b : f.conect[a])
                    if (b >= begin && b < end) bonds.push_back(uint32_t(b - begin));
            r.conect.push_back(std::move(bonds));
            r.ter_after.push_back("");
        }
        out.push_back(std::move(r));
        begin = end;
    }
    return out;
}

} // namespace declash

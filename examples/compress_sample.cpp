// The compression of random periodic samples of entangled fibres (Durville 2004, the paper's
// figures 7 and 8): for each sample, one progress line per converged increment, and in the
// output folder curves.csv, fibres.pvd / contacts.pvd (ParaView), checkpoint.txt and
// summary.json, written as the run goes; at the end load.png and contacts.png (all samples on
// one figure, natural and log-log) by scripts/plot_compression.py.
//
// Usage: compress_sample [options]; --help lists them with their defaults.
#include <tangle/experiment/compression.hpp>
#include <tangle/experiment/shear.hpp>
#include <tangle/tangle.hpp>

#include <algorithm>
#include <atomic>
#include <charconv>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

#if defined(__GLIBC__)
#include <malloc.h>
#endif
#if defined(__unix__)
#include <unistd.h>
#endif

#ifndef TANGLE_PLOT_SCRIPT
#define TANGLE_PLOT_SCRIPT ""
#endif

namespace {

using namespace tangle;
namespace ex = tangle::experiment;

struct Options {
    ex::CompressionSettings settings;
    int samples = 1;
    std::filesystem::path resume;
    bool plots = true;
    bool quiet = false;
    bool force = false;
    std::vector<std::string> given; ///< the options of the command line, in order
};

/// Set by SIGINT / SIGTERM: the run ends after its next converged increment, with a checkpoint.
std::atomic<bool> stop_requested{false};

extern "C" void on_stop_signal(int sig) {
    stop_requested.store(true, std::memory_order_relaxed);
#if defined(__unix__)
    static constexpr char msg[] =
        "\ncompress_sample: stopping after the next converged increment, with a checkpoint "
        "(once more to quit at once, losing the increment under way)\n";
    [[maybe_unused]] const auto n = write(STDERR_FILENO, msg, sizeof(msg) - 1);
#endif
    std::signal(sig, SIG_DFL); // a second signal ends the process
}

/// The files a run writes into its folder: a folder holding one of these holds a run.
bool is_run_file(const std::filesystem::path& p) {
    const std::string name = p.filename().string();
    for (const char* f :
         {"settings.txt", "summary.json", "curves.csv", "checkpoint.txt", "fibres.pvd",
          "contacts.pvd", "load.png", "contacts.png"}) {
        if (name == f) {
            return true;
        }
    }
    // ParaView frames: fibres_NNNNNN.vtp, contacts_NNNNNN.vtp.
    for (const std::string stem : {"fibres_", "contacts_"}) {
        if (name.size() == stem.size() + 10 && name.starts_with(stem) && name.ends_with(".vtp")
            && name.find_first_not_of("0123456789", stem.size()) == stem.size() + 6) {
            return true;
        }
    }
    return false;
}

std::vector<std::filesystem::path> run_files(const std::filesystem::path& folder) {
    std::vector<std::filesystem::path> out;
    std::error_code error;
    if (!std::filesystem::is_directory(folder, error)) {
        return out;
    }
    for (const auto& entry : std::filesystem::directory_iterator(folder)) {
        if (entry.is_regular_file() && is_run_file(entry.path())) {
            out.push_back(entry.path());
        }
    }
    return out;
}

/// A folder name: anything but empty.
std::filesystem::path
folder(const std::string& flag, const std::string& text, const std::string& expected) {
    if (text.empty()) {
        throw InvalidArgument("option " + flag + ": an empty folder name: expected " + expected);
    }
    return text;
}

struct Flag {
    std::string help;
    ex::ParameterGroup group;
    std::function<void(const std::string&)> set;
    std::function<std::string()> show;
};

/// The command line: the parameters with a flag (experiment::parameters(), the one table of
/// keys, ranges and help), and the options of the program itself.
std::map<std::string, Flag> flags(Options& o) {
    using G = ex::ParameterGroup;
    auto& s = o.settings;
    std::map<std::string, Flag> m;
    for (const ex::Parameter& p : ex::parameters()) {
        if (!p.flag.empty()) {
            m[std::string(p.flag)] = {
                std::string(p.help), p.group, [&s, &p](const std::string& v) { p.set(s, v); },
                [&s, &p] { return p.show(s); }};
        }
    }
    m["--box"] = {
        "side of the cubic box (x, y, z alike)", G::sample,
        [&s](const std::string& v) {
            const auto& table = ex::parameters();
            std::find_if(table.begin(), table.end(), [](const ex::Parameter& p) {
                return p.key == "box_x";
            })->set(s, v);
            s.sample.box.setConstant(s.sample.box.x());
        },
        [&s] {
            std::ostringstream out;
            out << s.sample.box.x();
            return out.str();
        }};
    m["--samples"] = {
        "number of samples (successive seeds); several go to OUT/sample-SEED/", G::sample,
        [&o](const std::string& v) { o.samples = ex::parse_integer("--samples", v); },
        [&o] { return std::to_string(o.samples); }};
    m["--out"] = {
        "results folder", G::output,
        [&s](const std::string& v) {
            s.output = folder("--out", v, "the results folder (leave --out out for the default)");
        },
        [&s] { return s.output.string(); }};
    m["--resume"] = {
        "continue the run in this folder from its checkpoint (its settings.txt decides)", G::output,
        [&o](const std::string& v) {
            o.resume = folder("--resume", v, "the folder of the run to continue");
        },
        [] { return std::string("-"); }};
    return m;
}

/// "  --name VALUE   help (default d)", the help wrapped at 100 columns under itself.
void print_option(const std::string& name, const std::string& help) {
    constexpr std::size_t indent = 24;
    constexpr std::size_t width = 100;
    std::string line = "  " + name;
    line.resize(std::max(line.size() + 1, indent), ' ');
    std::istringstream words(help);
    std::string w;
    bool first = true;
    while (words >> w) {
        if (!first && line.size() + 1 + w.size() > width) {
            std::cout << line << '\n';
            line.assign(indent, ' ');
            first = true;
        }
        line += (first ? "" : " ") + w;
        first = false;
    }
    std::cout << line << '\n';
}

/// --help (the options most runs change) or --help-all (the numerical ones too), in groups.
void usage(Options& o, bool all) {
    std::cout << "compress_sample [options]\n\n"
                 "Compression of random periodic samples of entangled fibres (Durville 2004)\n"
                 "between two rigid faces, with load and contact counts against the volume\n"
                 "fraction. Defaults: the paper's sample (unit box, r = 0.0166, R = 0.27, 2 %,\n"
                 "mu = 0.2, quadratic elements) compressed to 90 %: about 1 to 5 minutes on one\n"
                 "core with the release build. A quick run (about 20 s):\n"
                 "  compress_sample --box 0.5 --compression 0.5 --out results/quick\n";
    // The groups in their order; in each, the program's options, then the parameters in the
    // order of experiment::parameters().
    auto table = flags(o);
    std::vector<std::string> order = {"--seed", "--samples", "--box", "--out", "--resume"};
    for (const ex::Parameter& p : ex::parameters()) {
        if (!p.flag.empty() && std::find(order.begin(), order.end(), p.flag) == order.end()) {
            order.emplace_back(p.flag);
        }
    }
    using G = ex::ParameterGroup;
    for (const G g : {G::sample, G::material, G::contact, G::loading, G::output, G::numerics}) {
        if (g == G::numerics && !all) {
            continue;
        }
        std::cout << '\n'
                  << ex::group_name(g) << (g == G::numerics ? " (--help-all)" : "") << ":\n";
        for (const auto& name : order) {
            const Flag& f = table.at(name);
            if (f.group == g) {
                print_option(name + " V", f.help + " (default " + f.show() + ")");
            }
        }
    }
    if (all) {
        std::cout << '\n';
    } else {
        std::cout << "\n(--help-all also lists the numerical options: penalty, damping, contact "
                     "loop, viscosity)\n\n";
    }
    print_option("--force", "replace the run already in the results folder");
    print_option("--no-plots", "do not call scripts/plot_compression.py (load.png, contacts.png)");
    print_option("--quiet", "no progress lines");
    print_option("--help, --help-all", "this list; with the numerical options");
    std::cout << "\nProgress: one line per converged increment, with the share of the target and "
                 "an\nestimate of the time left. Ctrl-C (SIGINT) or SIGTERM ends the run after "
                 "the next\nconverged increment with a checkpoint (--resume continues it); the "
                 "plots are\nrefreshed at checkpoints a minute apart or more.\n"
                 "Exit status: 0 when every sample reached its target, 3 when one ended early or\n"
                 "was interrupted (its files kept), 2 on bad input or an error.\n";
}

Options parse(int argc, char** argv) {
    Options o;
    o.settings.output = "results/compression";
    auto table = flags(o);
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--help" || a == "-h" || a == "--help-all") {
            Options d;
            d.settings.output = o.settings.output;
            usage(d, a == "--help-all");
            std::exit(0);
        }
        if (a == "--no-plots") {
            o.plots = false;
            continue;
        }
        if (a == "--quiet") {
            o.quiet = true;
            continue;
        }
        if (a == "--force") {
            o.force = true;
            continue;
        }
        const auto it = table.find(a);
        if (it == table.end()) {
            throw InvalidArgument("unknown option " + a + ": see --help for the list");
        }
        if (i + 1 >= argc) {
            throw InvalidArgument("option " + a + ": expected a value after it");
        }
        it->second.set(argv[++i]);
        o.given.push_back(a);
    }
    require(o.samples >= 1, "--samples", o.samples, ">= 1");
    if (o.force && !o.resume.empty()) {
        throw InvalidArgument("option --force with --resume: a resumed run keeps its files");
    }
    return o;
}

/// With --resume the run's settings.txt decides: an option given with it must say what the run
/// has (run control aside: --stop-after, --verbose-solver).
void check_resume_options(const Options& o, const ex::CompressionSettings& stored) {
    Options run;
    run.settings = stored;
    run.settings.output = o.resume;
    Options given = o;
    auto table = flags(given);
    auto stored_table = flags(run);
    for (const auto& a : o.given) {
        if (a == "--resume" || a == "--stop-after" || a == "--verbose-solver") {
            continue;
        }
        if (a == "--samples") {
            throw InvalidArgument("option --samples with --resume: a resume continues one run");
        }
        const std::string have = stored_table.at(a).show();
        const std::string want = table.at(a).show();
        if (have != want) {
            throw InvalidArgument(
                "option " + a + " " + want + " with --resume: the run in " + o.resume.string()
                + " has " + have + " (its settings.txt decides; start a new run to change it)");
        }
    }
}

} // namespace

int main(int argc, char** argv) {
#if defined(__GLIBC__)
    // Memory freed by one symbolic analysis of the tangent serves the next: allocations of any
    // size come from the heap, which is never given back. With glibc's defaults (blocks above
    // 128 KiB mapped afresh, the heap trimmed) the runs spent their system time on page faults:
    // seed 1 to 90 % took 726 000 minor faults and 122.7 s, 67 000 and 117.0 s with these.
    mallopt(M_MMAP_THRESHOLD, 1 << 30);
    mallopt(M_TRIM_THRESHOLD, -1);
#endif
    try {
        Options o = parse(argc, argv);
        std::ostream* progress = o.quiet ? nullptr : &std::cout;
        std::vector<std::filesystem::path> folders;
        std::signal(SIGINT, on_stop_signal);
        std::signal(SIGTERM, on_stop_signal);
        const std::filesystem::path script = TANGLE_PLOT_SCRIPT;
        const std::filesystem::path plots_at = o.resume.empty() ? o.settings.output : o.resume;
        auto plot_command = [&](const std::vector<std::filesystem::path>& runs) {
            std::string cmd =
                "/usr/bin/python3 '" + script.string() + "' --out '" + plots_at.string() + "'";
            for (const auto& f : runs) {
                cmd += " '" + f.string() + "'";
            }
            return cmd;
        };
        // The plots refreshed at a checkpoint at least a minute after their last refresh (a
        // plot costs about two seconds), so that an interrupted or killed run has them too.
        using clock = std::chrono::steady_clock;
        auto plotted = clock::now();
        ex::RunHooks hooks;
        hooks.stop = &stop_requested;
        auto refresh_plots = [&](const std::filesystem::path& current) {
            if (!o.plots || script.empty() || clock::now() - plotted < std::chrono::minutes(1)) {
                return;
            }
            std::vector<std::filesystem::path> runs = folders;
            runs.push_back(current);
            const std::string cmd = plot_command(runs) + " > /dev/null 2>&1";
            [[maybe_unused]] const int rc = std::system(cmd.c_str());
            plotted = clock::now();
        };
        bool early = false; // a sample that stopped before its target: exit status 3
        if (!o.resume.empty()) {
            std::ifstream in(o.resume / "settings.txt");
            require(
                static_cast<bool>(in), "--resume: settings", (o.resume / "settings.txt").string(),
                "the settings.txt of an earlier run");
            ex::CompressionSettings s = ex::read_settings(in);
            check_resume_options(o, s);
            s.output = o.resume;
            // Run control, not physics: taken from this command line.
            s.stop_after = o.settings.stop_after;
            s.solver_verbose = o.settings.solver_verbose;
            hooks.checkpoint = [&] { refresh_plots(o.resume); };
            const auto r = s.shear > 0 ? ex::run_shear(s, progress, true, hooks)
                                       : ex::run_compression(s, progress, true, hooks);
            early = !r.completed;
            folders.push_back(o.resume);

        } else {
            // Every value and every folder checked before any sample is generated.
            o.settings.check();
            std::vector<ex::CompressionSettings> runs;
            for (int k = 0; k < o.samples; ++k) {
                ex::CompressionSettings s = o.settings;
                s.sample.seed = o.settings.sample.seed + static_cast<std::uint64_t>(k);
                if (o.samples > 1) {
                    s.output = o.settings.output / ("sample-" + std::to_string(s.sample.seed));
                }
                const auto earlier = run_files(s.output);
                if (!earlier.empty() && !o.force) {
                    throw InvalidArgument(
                        "results folder " + s.output.string() + " holds an earlier run ("
                        + earlier.front().filename().string()
                        + "): expected a new folder (--out), --resume " + s.output.string()
                        + " to continue it, or --force to replace it");
                }
                runs.push_back(s);
            }
            for (const auto& s : runs) {
                for (const auto& f : run_files(s.output)) {
                    std::filesystem::remove(f); // --force: no stale frames left
                }
                if (stop_requested.load()) {
                    break; // the samples after an interrupted one are not started
                }
                hooks.checkpoint = [&] { refresh_plots(s.output); };
                const auto r = s.shear > 0 ? ex::run_shear(s, progress, false, hooks)
                                           : ex::run_compression(s, progress, false, hooks);
                folders.push_back(s.output);
                if (!r.completed) {
                    early = true;
                    if (progress != nullptr) {
                        *progress << "sample " << s.sample.seed << " ended early: " << r.message
                                  << " (its files are kept)\n";
                    }
                }
            }
        }
        if (o.plots) {
            if (script.empty() || !std::filesystem::exists(script)) {
                std::cout << "plots: scripts/plot_compression.py not found; run it by hand\n";
            } else {
                const std::string cmd = plot_command(folders);
                if (std::system(cmd.c_str()) != 0) {
                    std::cout << "plots: " << cmd
                              << " failed (results kept; needs Debian's "
                                 "python3-matplotlib)\n";
                }
            }
        }
        return early ? 3 : 0;
    } catch (const std::exception& e) {
        std::cerr << "compress_sample: " << e.what() << '\n';
        return 2;
    }
}

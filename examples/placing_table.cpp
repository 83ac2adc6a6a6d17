// The paper's placing comparison (arXiv 2011.03882, Table I and the long-horizon
// prediction figure): three placing tasks that put the held object on the table,
// solved by the learned extended body schema ("ours") and by the four neural-network
// dynamics baselines
//   a: 2-D (u, v) keypoints of the vision-only detector     b: 3-D (u, v, depth), vision-only
//   c: 2-D keypoints of the multimodal detector              d: 3-D, multimodal
// all planned with the same T = 10 gradient-based optimiser (control::optimizeActionSequence
// with the same restarts), so the only difference between the methods is the model.
//
//   placing_table tasks --out DIR                     draw the three tasks (DIR/placing_tasks.png)
//   placing_table run --out DIR [--shard i/N] [--full] [--seeds N] [--objects t,mug,box]
//                 [--grasps N] [--detector-steps N] [--detector-trainings N] [--detector-threads N]
//                 [--max-epochs N] [--multimodal-detector FILE]
//   placing_table summarise --out DIR                 DIR/placing_table.md, DIR/long_horizon.png
//
// A job is (object, grasp, seed): collect the protocol's data with that object and grasp,
// train the multimodal and the vision-only detector, fit the schema on the multimodal
// detections, train the four networks on the 2 000 sine-motion transitions (keypoints
// detected on rendered frames) until their held-out NMSE < 0.1, and run the three tasks
// with every method. `run` executes every N-th job of the sweep (--shard i/N) and writes one
// result file per job, DIR/jobs/<id>.json, atomically; `summarise` reads whatever result
// files exist. Default sweep: the T object, grasp 0, seed 0 (one job); --full: the three
// objects x 4 grasps x 5 seeds (60 jobs).
//
// Metrics, per task and method, at 64×64 (the detectors' input):
//  - the paper's: RMSE in pixels between the keypoints detected on the final image and on
//    the goal image, by one judge for all methods (the multimodal detector of the job);
//  - the ground truth: RMSE between the object's true keypoints at the final and at the goal
//    configuration.
// Long-horizon prediction: per model, the pixel error between its predicted keypoints and
// its own detector's keypoints on the frames actually reached, at every step, along the
// executed placing actions of "ours" and along a seeded random action sequence.

// The parts live in examples/placing_table/ (one translation unit each, see stages.hpp); this
// file parses the arguments, runs the sweep's jobs and summarises their result files.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "kinegrad/detail/atomic_file.hpp"
#include "placing_table/stages.hpp"

using namespace kinegrad;
using namespace kinegrad_examples;
using namespace kinegrad_examples::placing;

namespace {

const double kPaperOurs[] = {4.85, 2.04, 2.06};  // the paper's simulation figures for ours (px)

std::vector<JobSpec> sweep(const RunOptions& ro) {
  std::vector<JobSpec> jobs;
  const std::vector<std::string> objects = ro.full ? std::vector<std::string>{"t", "mug", "box"} : ro.objects;
  const int grasps = ro.full ? 4 : ro.grasps, seeds = ro.full ? 5 : ro.seeds;
  for (int s = 0; s < seeds; ++s)
    for (const auto& o : objects)
      for (int g = 0; g < grasps; ++g) jobs.push_back({o, g, s});
  return jobs;
}

int run(const RunOptions& ro) {
  std::filesystem::create_directories(ro.out + "/jobs");
  const std::vector<PlacingTask> tasks = placingTasks();
  const std::vector<JobSpec> jobs = sweep(ro);
  int done = 0;
  for (size_t i = static_cast<size_t>(ro.shard); i < jobs.size(); i += static_cast<size_t>(ro.shards)) {
    const std::string path = ro.out + "/jobs/" + jobs[i].id() + ".json";
    if (std::filesystem::exists(path)) {
      std::printf("%s: exists, skipped\n", jobs[i].id().c_str());
      continue;
    }
    std::printf("%s: job %zu of %zu (shard %d/%d)\n", jobs[i].id().c_str(), i + 1, jobs.size(), ro.shard, ro.shards);
    std::fflush(stdout);
    const Json r = runJob(jobs[i], ro, tasks);
    kinegrad::detail::writeFileAtomic(path, r.dump(1) + "\n", "placing_table");
    std::printf("%s: done in %.0f s -> %s\n", jobs[i].id().c_str(), r["seconds"].get<double>(), path.c_str());
    ++done;
  }
  std::printf("shard %d/%d: %d job(s) run\n", ro.shard, ro.shards, done);
  return 0;
}

// ---------------------------------------------------------------------------------------------
// Summary.

struct Stat {
  std::vector<double> v;
  double mean() const {
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? std::nan("") : s / double(v.size());
  }
  double sd() const {
    if (v.size() < 2) return 0;
    const double m = mean();
    double s = 0;
    for (double x : v) s += (x - m) * (x - m);
    return std::sqrt(s / double(v.size() - 1));
  }
  double median() const {
    if (v.empty()) return std::nan("");
    std::vector<double> w = v;
    std::sort(w.begin(), w.end());
    const size_t n = w.size();
    return n % 2 ? w[n / 2] : 0.5 * (w[n / 2 - 1] + w[n / 2]);
  }
};

int summarise(const std::string& out) {
  std::vector<Json> results;
  if (std::filesystem::exists(out + "/jobs"))
    for (const auto& e : std::filesystem::directory_iterator(out + "/jobs"))
      if (e.path().extension() == ".json") {
        std::ifstream f(e.path());
        try {
          results.push_back(Json::parse(f));
        } catch (const std::exception& ex) {
          std::fprintf(stderr, "summarise: skipping %s: %s\n", e.path().c_str(), ex.what());
        }
      }
  if (results.empty()) {
    std::fprintf(stderr, "summarise: no result files in %s/jobs\n", out.c_str());
    return 1;
  }
  std::map<std::string, Stat> paper, truth, own, nmse, nmse_kp, epochs, best_epochs, schema_nmse, schema_nmse_kp;
  std::map<std::string, std::vector<Stat>> lh_place, lh_random;
  std::map<std::string, int> constant_keypoints;  // per network: jobs whose held-out keypoints never change
  int ntasks = 0;
  for (const Json& r : results) {
    for (const auto& [key, n] : r["networks"].items()) {
      nmse[key].v.push_back(n["nmse"].get<double>());
      // null: the job's detector gave the same keypoints on every held-out frame (undefined NMSE).
      if (n.contains("nmse_keypoints") && n["nmse_keypoints"].is_number())
        nmse_kp[key].v.push_back(n["nmse_keypoints"].get<double>());
      else if (n.contains("nmse_keypoints"))
        ++constant_keypoints[key];
      epochs[key].v.push_back(n["epochs"].get<double>());
      if (n.contains("best_epoch")) best_epochs[key].v.push_back(n["best_epoch"].get<double>());
    }
    for (const char* key : {"held_out_nmse_2d", "held_out_nmse_3d"})  // since session 24
      if (r.contains("schema") && r["schema"].contains(key)) {
        schema_nmse[key].v.push_back(r["schema"][key]["nmse"].get<double>());
        if (r["schema"][key]["nmse_keypoints"].is_number())  // null: the detector's keypoints never change
          schema_nmse_kp[key].v.push_back(r["schema"][key]["nmse_keypoints"].get<double>());
      }
    int ti = 0;
    for (const Json& t : r["tasks"]) {
      for (const char* m : kMethods) {
        const std::string k = std::to_string(ti) + "/" + m;
        paper[k].v.push_back(t["methods"][m]["paper_rmse"].get<double>());
        truth[k].v.push_back(t["methods"][m]["truth_rmse"].get<double>());
        own[k].v.push_back(t["methods"][m]["own_detector_rmse"].get<double>());
        for (int which = 0; which < 2; ++which) {
          const Json& e = t["long_horizon"][which ? "random" : "placing"][m];
          auto& st = (which ? lh_random : lh_place)[m];
          st.resize(e.size());
          for (size_t s = 0; s < e.size(); ++s) st[s].v.push_back(e[s].get<double>());
        }
      }
      ++ti;
    }
    ntasks = std::max(ntasks, ti);
  }
  auto cell = [](const Stat& s) {
    char b[64];
    std::snprintf(b, sizeof b, "%.2f (%.2f)", s.mean(), s.sd());
    return std::string(b);
  };
  std::string md = "# Placing table (" + std::to_string(results.size()) + " job(s))\n\n";
  md += "Mean (sd) over jobs of the RMSE in pixels at 64x64. Paper's metric: keypoints detected (by the job's "
        "multimodal detector) on the final image against those on the goal image; ground truth: the object's true "
        "keypoints at the final against the goal configuration.\n\n";
  md += "| method | metric |";
  for (int t = 0; t < ntasks; ++t) md += " task " + std::to_string(t + 1) + " |";
  md += "\n|---|---|";
  for (int t = 0; t < ntasks; ++t) md += "---|";
  md += "\n";
  for (int m = 0; m < 5; ++m) {
    for (int which = 0; which < 3; ++which) {
      const char* metric = which == 0 ? "paper's" : which == 1 ? "ground truth" : "own detector";
      md += std::string("| ") + (which == 0 ? kMethodNames[m] : "") + " | " + metric + " |";
      for (int t = 0; t < ntasks; ++t) {
        const std::string k = std::to_string(t) + "/" + kMethods[m];
        md += " " + cell((which == 0 ? paper : which == 1 ? truth : own)[k]) + " |";
      }
      md += "\n";
    }
  }
  md += "| paper (simulation), ours | paper's |";
  for (int t = 0; t < ntasks && t < 3; ++t) md += " " + std::to_string(kPaperOurs[t]).substr(0, 4) + " |";
  // The networks are planned with the weights of their lowest held-out evaluation (keep_best), so the NMSE
  // is that evaluation's, not the last epoch's.
  md += "\n\nNetwork baselines, held-out NMSE of the weights used for planning (those of the lowest held-out "
        "evaluation; median and mean over jobs, one degenerate detector can dominate the mean; in brackets the "
        "keypoint coordinates' median alone, the mean epoch of those weights and the epochs trained):";
  for (const auto& [k, s] : nmse) {
    char b[256];
    const auto be = best_epochs.find(k);
    std::snprintf(b, sizeof b, " %s median %.3f, mean %.3f (keypoints %.3f; epoch %.0f of %.0f)", k.c_str(),
                  s.median(), s.mean(), nmse_kp[k].median(),
                  be == best_epochs.end() ? epochs[k].mean() : be->second.mean(), epochs[k].mean());
    md += b;
    const auto c = constant_keypoints.find(k);
    if (c != constant_keypoints.end())
      md += ", " + std::to_string(c->second) + " job(s) left out of the keypoints' NMSE: their detector gave the "
            "same keypoints on every held-out frame";
    md += ";";
  }
  if (!schema_nmse.empty()) {
    const Stat& s2 = schema_nmse["held_out_nmse_2d"];
    const Stat& s3 = schema_nmse["held_out_nmse_3d"];
    char b[256];
    std::snprintf(b, sizeof b,
                  "\n\nOurs (the schema), one-step NMSE by the same formula on the held-out transitions of c and d "
                  "(%zu job(s)): 2-D %.3f (keypoints %.3f), 3-D %.3f (keypoints %.3f).",
                  s2.v.size(), s2.mean(), schema_nmse_kp["held_out_nmse_2d"].mean(), s3.mean(),
                  schema_nmse_kp["held_out_nmse_3d"].mean());
    md += b;
  }
  md += "\n";
  kinegrad::detail::writeFileAtomic(out + "/placing_table.md", md, "placing_table summarise");
  std::printf("%s", md.c_str());

  // Long-horizon plot (gnuplot: scripts/install_deps.sh --experiments).
  {
    std::ofstream dat(out + "/long_horizon.dat");
    for (int which = 0; which < 2; ++which) {
      dat << "# " << (which ? "random" : "placing") << ": step then mean error per method (ours a b c d)\n";
      auto& lh = which ? lh_random : lh_place;
      for (size_t s = 0; s < lh["ours"].size(); ++s) {
        dat << s + 1;
        for (const char* m : kMethods) dat << " " << (s < lh[m].size() ? lh[m][s].mean() : std::nan(""));
        dat << "\n";
      }
      dat << "\n\n";
    }
  }
  const std::string gp = out + "/long_horizon.gp";
  {
    std::ofstream g(gp);
    g << "set terminal pngcairo size 1200,480 font 'sans,11'\nset output '" << out << "/long_horizon.png'\n"
      << "set multiplot layout 1,2\nset grid\nset logscale y\nset xlabel 'horizon step t'\n"
      << "set ylabel 'prediction error (RMSE px at 64x64, vs own detections)'\nset key top left\n";
    for (int which = 0; which < 2; ++which) {
      g << "set title '" << (which ? "along a random action sequence" : "along the executed placing actions") << "'\n";
      g << "plot ";
      for (int m = 0; m < 5; ++m)
        g << (m ? ", " : "") << "'" << out << "/long_horizon.dat' index " << which << " using 1:" << m + 2
          << " with linespoints lw 2 title '" << kMethodNames[m] << "'";
      g << "\n";
    }
    g << "unset multiplot\n";
  }
  const std::string cmd = "gnuplot '" + gp + "' 2>&1";
  if (std::system(cmd.c_str()) != 0)
    std::fprintf(stderr, "summarise: gnuplot failed or is missing (scripts/install_deps.sh --experiments); the data "
                         "is in %s/long_horizon.dat\n", out.c_str());
  else
    std::printf("wrote %s/placing_table.md and %s/long_horizon.png\n", out.c_str(), out.c_str());
  return 0;
}

[[noreturn]] void usage() {
  std::fprintf(stderr,
               "usage: placing_table tasks --out DIR\n"
               "       placing_table run --out DIR [--shard i/N] [--full] [--seeds N] [--objects t,mug,box] "
               "[--grasps N] [--detector-steps N] [--detector-trainings N] [--detector-threads N] [--max-epochs N] "
               "[--multimodal-detector FILE]\n"
               "       placing_table summarise --out DIR\n");
  std::exit(2);
}

}  // namespace

namespace {
/// A whole decimal integer in [lo, hi], or exit 2 naming the option (atoi read "6k" as 6 and "x" as 0).
int countOption(const char* option, const std::string& text, int lo, int hi) {
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || end == text.c_str() || *end != '\0' || errno != 0 || v < lo || v > hi) {
    std::fprintf(stderr, "placing_table: %s expects an integer in %d..%d, got '%s'\n", option, lo, hi, text.c_str());
    std::exit(2);
  }
  return int(v);
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) usage();
  const std::string cmd = argv[1];
  RunOptions ro;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage();
      return argv[++i];
    };
    if (a == "--out") {
      ro.out = value();
    } else if (a == "--shard") {
      const std::string v = value();
      if (std::sscanf(v.c_str(), "%d/%d", &ro.shard, &ro.shards) != 2 || ro.shards < 1 || ro.shard < 0 ||
          ro.shard >= ro.shards) {
        std::fprintf(stderr, "placing_table: --shard: expected i/N with 0 <= i < N, got '%s'\n", v.c_str());
        return 2;
      }
    } else if (a == "--full") {
      ro.full = true;
    } else if (a == "--seeds") {
      ro.seeds = countOption("--seeds", value(), 1, 1000);
    } else if (a == "--grasps") {
      ro.grasps = countOption("--grasps", value(), 1, 4);
    } else if (a == "--objects") {
      ro.objects.clear();
      std::string v = value();
      for (size_t s = 0, c; s <= v.size(); s = c + 1) {
        c = v.find(',', s);
        if (c == std::string::npos) c = v.size();
        ro.objects.push_back(v.substr(s, c - s));
      }
    } else if (a == "--detector-steps") {
      ro.detector_steps = countOption("--detector-steps", value(), 0, 10000000);
    } else if (a == "--detector-trainings") {
      ro.detector_trainings = countOption("--detector-trainings", value(), 1, 100);
    } else if (a == "--detector-threads") {
      ro.detector_threads = countOption("--detector-threads", value(), 0, 1024);
    } else if (a == "--multimodal-detector") {
      ro.multimodal_detector = value();
    } else if (a == "--max-epochs") {
      ro.max_epochs = countOption("--max-epochs", value(), 1, 100000000);
    } else {
      usage();
    }
  }
  if (ro.out.empty()) usage();
  Eigen::setNbThreads(1);
  try {
    if (cmd == "tasks") return drawTasks(ro.out);
    if (cmd == "run") return run(ro);
    if (cmd == "summarise" || cmd == "summarize") return summarise(ro.out);
  } catch (const kinegrad::Error& e) {
    std::printf("FAIL: %s\n", e.what());
    return 1;
  }
  usage();
}

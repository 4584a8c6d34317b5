// GMapping (openslam_gmapping's GridSlamProcessor) on one CARMEN log, set up
// the way the ROS wrapper slam_gmapping sets it up, for bench_gmapping.py.
//
//   driver LOG OUT key=value ...
//
// LOG: plain-text CARMEN log; its FLASER lines are fed in order, each with
// the pose of its odometry fields (the laser's own pose: no laser offset).
// OUT: the best particle's path, one line "time x y theta" per processed scan,
// then one line "#stats key=value ..." (loop CPU, RSS before the filter, the
// filter's peak RSS, the process's).
// Keys (all required, the benchmark passes every one): particles, srr, srt,
// str, stt, linear_update, angular_update, resample_threshold, sigma,
// kernel, lstep, astep, iterations, lsigma, ogain, lskip, min_score,
// max_urange, max_range, delta, llsamplerange, llsamplestep,
// lasamplerange, lasamplestep, angle_min, angle_increment, generate_map
// (0: endpoints only, as slam_gmapping runs it; 1: full particle maps),
// seed.
//
// GMapping prints progress on stdout and stderr; the caller discards both.

#include <sys/resource.h>
#include <time.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <gmapping/gridfastslam/gridslamprocessor.h>
#include <gmapping/sensor/sensor_range/rangereading.h>
#include <gmapping/sensor/sensor_range/rangesensor.h>
#include <gmapping/utils/stat.h>

namespace {

struct Scan {
  double t;
  std::vector<double> ranges;
  GMapping::OrientedPoint pose;
};

double cpu_seconds() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

double peak_rss_mb() {
  rusage u;
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0;
}

// A size from /proc/self/status: "VmRSS:" resident now, "VmHWM:" its peak.
double status_mb(const std::string& name) {
  std::ifstream status("/proc/self/status");
  std::string key;
  double kb = 0;
  while (status >> key) {
    if (key == name) {
      status >> kb;
      break;
    }
  }
  return kb / 1024.0;
}

// Start VmHWM afresh (Linux 4.0+): the filter's own peak, not the log's.
void reset_peak() { std::ofstream("/proc/self/clear_refs") << "5"; }

[[noreturn]] void fail(const std::string& what) {
  std::cerr << "driver: " << what << std::endl;
  std::exit(2);
}

// FLASER n r_1 .. r_n x y theta odom_x odom_y odom_theta t host logger_t
std::vector<Scan> read_flaser(const std::string& path) {
  std::ifstream in(path);
  if (!in) fail(path + ": cannot open");
  std::vector<Scan> scans;
  std::string line;
  size_t number = 0;
  while (std::getline(in, line)) {
    ++number;
    std::istringstream words(line);
    std::string tag;
    if (!(words >> tag) || tag != "FLASER") continue;
    size_t n = 0;
    if (!(words >> n) || n == 0) fail(path + ":" + std::to_string(number) + ": bad beam count");
    Scan s;
    s.ranges.resize(n);
    for (auto& r : s.ranges)
      if (!(words >> r)) fail(path + ":" + std::to_string(number) + ": too few ranges");
    double x, y, th, ox, oy, oth;
    if (!(words >> x >> y >> th >> ox >> oy >> oth >> s.t))
      fail(path + ":" + std::to_string(number) + ": bad pose or time");
    s.pose = GMapping::OrientedPoint(ox, oy, oth);
    scans.push_back(std::move(s));
  }
  if (scans.empty()) fail(path + ": no FLASER line");
  return scans;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) fail("usage: driver LOG OUT key=value ...");
  std::map<std::string, double> p;
  for (int i = 3; i < argc; ++i) {
    std::string kv(argv[i]);
    auto eq = kv.find('=');
    if (eq == std::string::npos) fail("not key=value: " + kv);
    p[kv.substr(0, eq)] = std::atof(kv.c_str() + eq + 1);
  }
  auto get = [&](const char* key) {
    auto it = p.find(key);
    if (it == p.end()) fail(std::string("missing key ") + key);
    return it->second;
  };

  const std::vector<Scan> scans = read_flaser(argv[1]);
  const unsigned beams = scans.front().ranges.size();

  // The beam angles are the benchmark's, not GMapping's centred default.
  auto* laser = new GMapping::RangeSensor("FLASER", beams, get("angle_increment"),
                                          GMapping::OrientedPoint(0, 0, 0), 0.0, get("max_range"));
  for (unsigned i = 0; i < beams; ++i)
    laser->beams()[i].pose.theta = get("angle_min") + i * get("angle_increment");
  laser->updateBeamsLookup();
  GMapping::SensorMap sensors;
  sensors.insert(std::make_pair(laser->getName(), laser));

  reset_peak();
  const double rss_ready = status_mb("VmRSS:");
  auto* gsp = new GMapping::GridSlamProcessor();
  gsp->setSensorMap(sensors);
  gsp->setMatchingParameters(get("max_urange"), get("max_range"), get("sigma"), static_cast<int>(get("kernel")),
                             get("lstep"), get("astep"), static_cast<int>(get("iterations")), get("lsigma"),
                             get("ogain"), static_cast<unsigned>(get("lskip")));
  gsp->setMotionModelParameters(get("srr"), get("srt"), get("str"), get("stt"));
  gsp->setUpdateDistances(get("linear_update"), get("angular_update"), get("resample_threshold"));
  gsp->setUpdatePeriod(-1.0);
  gsp->setgenerateMap(get("generate_map") != 0.0);
  // slam_gmapping's default map box; GMapping grows it as the robot leaves it.
  gsp->GridSlamProcessor::init(static_cast<unsigned>(get("particles")), -100, -100, 100, 100, get("delta"),
                               scans.front().pose);
  gsp->setllsamplerange(get("llsamplerange"));
  gsp->setllsamplestep(get("llsamplestep"));
  gsp->setlasamplerange(get("lasamplerange"));
  gsp->setlasamplestep(get("lasamplestep"));
  gsp->setminimumScore(get("min_score"));
  GMapping::sampleGaussian(1, static_cast<unsigned long>(get("seed")));

  const double c0 = cpu_seconds();
  for (const Scan& s : scans) {
    GMapping::RangeReading reading(beams, s.ranges.data(), laser, s.t);
    reading.setPose(s.pose);
    gsp->processScan(reading);
  }
  const double loop_cpu = cpu_seconds() - c0;
  const double filter_peak = status_mb("VmHWM:");

  const auto& particles = gsp->getParticles();
  const GMapping::GridSlamProcessor::TNode* node = particles[gsp->getBestParticleIndex()].node;
  std::vector<const GMapping::GridSlamProcessor::TNode*> path;
  for (; node != nullptr; node = node->parent)
    if (node->reading != nullptr) path.push_back(node);

  std::ofstream out(argv[2]);
  if (!out) fail(std::string(argv[2]) + ": cannot write");
  out << std::setprecision(17);
  for (auto it = path.rbegin(); it != path.rend(); ++it)
    out << (*it)->reading->getTime() << ' ' << (*it)->pose.x << ' ' << (*it)->pose.y << ' ' << (*it)->pose.theta
        << '\n';
  out << "#stats loop_cpu_s=" << loop_cpu << " rss_ready_mb=" << rss_ready << " filter_peak_mb=" << filter_peak
      << " peak_rss_mb=" << peak_rss_mb()
      << " scans=" << scans.size() << " processed=" << path.size() << '\n';
  return out.good() ? 0 : 2;
}

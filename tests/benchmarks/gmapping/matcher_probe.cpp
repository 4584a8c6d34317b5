// GMapping's scan matcher alone (openslam_gmapping's ScanMatcher on a
// ScanMatcherMap of endpoints, as slam_gmapping keeps the particles' maps),
// for probe_matcher.py, which puts the same questions to this engine's.
//
//   matcher_probe IN
//
// IN, one record per line:
//   params delta xmin ymin xmax ymax urange range sigma kernel lstep astep iterations lsigma lskip
//   angles N a_0 ... a_{N-1}
//   register x y theta r_0 ... r_{N-1}     registers the scan's endpoints at the pose
//   probe x y theta r_0 ... r_{N-1}        prints one line (below)
// Each probe prints "score likelihood optimised_x optimised_y optimised_theta
// optimised_score optimised_likelihood", the score and likelihood at the pose
// given (ScanMatcher::score, likelihoodAndScore), then at the pose its hill
// climb (ScanMatcher::optimize) returns, with 17 significant digits.

#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <gmapping/scanmatcher/scanmatcher.h>

using GMapping::OrientedPoint;
using GMapping::Point;
using GMapping::ScanMatcher;
using GMapping::ScanMatcherMap;

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: matcher_probe IN\n";
    return 2;
  }
  std::ifstream in(argv[1]);
  std::string line, kind;
  ScanMatcher matcher;
  ScanMatcherMap* map = nullptr;
  std::vector<double> angles;
  std::cout << std::setprecision(17);
  while (std::getline(in, line)) {
    std::istringstream s(line);
    s >> kind;
    if (kind == "params") {
      double delta, xmin, ymin, xmax, ymax, urange, range, sigma, lstep, astep, lsigma;
      int kernel, iterations, lskip;
      s >> delta >> xmin >> ymin >> xmax >> ymax >> urange >> range >> sigma >> kernel >> lstep >> astep >>
          iterations >> lsigma >> lskip;
      map = new ScanMatcherMap(Point((xmin + xmax) * .5, (ymin + ymax) * .5), xmax - xmin, ymax - ymin, delta);
      matcher.setMatchingParameters(urange, range, sigma, kernel, lstep, astep, iterations, lsigma, lskip);
      matcher.setgenerateMap(false);
    } else if (kind == "angles") {
      int n;
      s >> n;
      angles.resize(n);
      for (int i = 0; i < n; i++) s >> angles[i];
      matcher.setLaserParameters(n, angles.data(), OrientedPoint(0, 0, 0));
    } else if (kind == "register" || kind == "probe") {
      OrientedPoint p;
      s >> p.x >> p.y >> p.theta;
      std::vector<double> r(angles.size());
      for (double& v : r) s >> v;
      if (kind == "register") {
        matcher.invalidateActiveArea();
        matcher.computeActiveArea(*map, p, r.data());
        matcher.registerScan(*map, p, r.data());
      } else {
        double score = matcher.score(*map, p, r.data()), sc, l, sc2, l2;
        matcher.likelihoodAndScore(sc, l, *map, p, r.data());
        OrientedPoint best;
        double best_score = matcher.optimize(best, *map, p, r.data());
        matcher.likelihoodAndScore(sc2, l2, *map, best, r.data());
        std::cout << score << " " << l << " " << best.x << " " << best.y << " " << best.theta << " " << best_score
                  << " " << l2 << "\n";
      }
    }
  }
  return 0;
}

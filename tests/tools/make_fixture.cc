// Writes tests/data/static_two_markers.c3d: two markers lying still for 5 minutes at 120 Hz,
// quantised to 0.01 mm like Vicon output. Noise per axis: white (sigma 0.02 mm), a
// Gauss-Markov term (T_c = 0.5 s, sigma 0.01 mm) and a 14.4 Hz line of 0.004 mm, plus a few
// 1-s occlusions. Reproducible: mocapnoise::Rng (splitmix64 + Box-Muller).
#include <cmath>
#include <cstdint>
#include <cstdio>

#include "mocapnoise/io.h"
#include "mocapnoise/simulate.h"

int main(int argc, char** argv) {
  using namespace mocapnoise;
  Rng rng(20191008);
  auto Normal = [&] { return rng.Normal(); };
  const char* out = argc > 1 ? argv[1] : "tests/data/static_two_markers.c3d";
  Recording rec;
  rec.rate_hz = 120;
  rec.frames = 120 * 300;
  const double origin[2][3] = {{166.5863, 320.114, 14.2}, {6.0088, 320.021, 14.1}};
  const double phi = std::exp(-1.0 / 120 / 0.5);
  for (int p = 0; p < 2; ++p) {
    MarkerTrack m;
    m.label = std::string(p == 0 ? "M1" : "M2");  // not operator=(const char*): GCC 12 -O3 false
                                                  // maybe-uninitialized in _M_replace
    double gm[3] = {0, 0, 0};
    for (size_t f = 0; f < rec.frames; ++f) {
      double t = double(f) / rec.rate_hz;
      double v[3];
      for (int a = 0; a < 3; ++a) {
        gm[a] = phi * gm[a] + 0.01 * std::sqrt(1 - phi * phi) * Normal();
        v[a] = origin[p][a] + 0.02 * Normal() + gm[a] + 0.004 * std::sin(2 * M_PI * 14.4 * t + a);
        v[a] = std::round(v[a] * 100) / 100;
      }
      bool occluded = (f / 120) % 97 == 13 + size_t(p);  // a 1-s occlusion every ~97 s
      m.x.push_back(occluded ? NAN : v[0]);
      m.y.push_back(occluded ? NAN : v[1]);
      m.z.push_back(occluded ? NAN : v[2]);
      m.flags.push_back(occluded ? 0 : kSampleValid);
      m.residual.push_back(occluded ? -1.0f : 0.4f);
    }
    rec.markers.push_back(std::move(m));
  }
  C3dWriteOptions opts;
  opts.storage = C3dStorage::kInt16;
  opts.scale = 0.01;
  WriteC3d(rec, out, opts);
  std::printf("wrote %s\n", out);
}

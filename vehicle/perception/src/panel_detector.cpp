

#include "triton/perception/panel_detector.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <initializer_list>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>
#include <utility>
#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#endif

namespace triton::perception {

namespace {

void require(bool ok, const char* field, double value, const char* why) {
  if (!ok) {
    std::ostringstream os;
    os << "PanelDetectorConfig field '" << field << "': value " << value << " " << why;
    throw std::invalid_argument(os.str());
  }
}

cv::Mat to_grey(const cv::Mat& in) {
  if (in.channels() == 1)
    return in;
  cv::Mat g;
  cv::cvtColor(in, g, in.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  return g;
}

cv::Point2d apply_h(const cv::Matx33d& h, const cv::Point2d& p) {
  const cv::Vec3d q = h * cv::Vec3d(p.x, p.y, 1.0);
  return {q[0] / q[2], q[1] / q[2]};
}

// R_p_q: the template plane frame Q (x = template u, y = template v, z into
// the face) expressed in the panel frame P (x out of the face, z down).
Eigen::Matrix3d r_p_q() {
  Eigen::Matrix3d r;
  r << 0, 0, -1, -1, 0, 0, 0, 1, 0;
  return r;
}

// Two nearest Hamming neighbours of each 256-bit query descriptor among the
// template's (brute force on packed 64-bit words). OpenCV's BFMatcher in the
// distribution build does not use the POPCNT instruction; this does, when
// the CPU has it (checked at run time).
struct Nearest2 {
  int index;
  int d1;
  int d2;
};

inline void knn2_body(const uint64_t* q, size_t nq, const uint64_t* t, size_t nt, Nearest2* out) {
  for (size_t i = 0; i < nq; ++i) {
    const uint64_t a0 = q[4 * i], a1 = q[4 * i + 1], a2 = q[4 * i + 2], a3 = q[4 * i + 3];
    int d1 = 1 << 20, d2 = 1 << 20, best = -1;
    for (size_t j = 0; j < nt; ++j) {
      const uint64_t* b = t + 4 * j;
      const int d = __builtin_popcountll(a0 ^ b[0]) + __builtin_popcountll(a1 ^ b[1]) +
                    __builtin_popcountll(a2 ^ b[2]) + __builtin_popcountll(a3 ^ b[3]);
      if (d < d2) {
        if (d < d1) {
          d2 = d1;
          d1 = d;
          best = static_cast<int>(j);
        } else {
          d2 = d;
        }
      }
    }
    out[i] = Nearest2{best, d1, d2};
  }
}

#if defined(__x86_64__) && defined(__GNUC__)
__attribute__((target("popcnt"))) void knn2_popcnt(const uint64_t* q, size_t nq, const uint64_t* t,
                                                   size_t nt, Nearest2* out) {
  knn2_body(q, nq, t, nt, out);
}
#endif

#if defined(__x86_64__) && defined(__GNUC__)
// The same search eight template descriptors at a time (AVX-512 with its
// 64-bit population count), on `blocks`: the template's descriptors as
// blocked(), each lane keeping its own two nearest, merged at the end.
__attribute__((target("avx512f,avx512vpopcntdq"))) void knn2_avx512(const uint64_t* q, size_t nq,
                                                                    const uint64_t* blocks,
                                                                    size_t nt, Nearest2* out) {
  const size_t nb = (nt + 7) / 8;
  const __m512i lanes = _mm512_set_epi64(7, 6, 5, 4, 3, 2, 1, 0);
  const __m512i far = _mm512_set1_epi64(1 << 20);
  const auto tail = static_cast<__mmask8>(nt % 8 == 0 ? 0xFF : (1u << (nt % 8)) - 1);
  for (size_t i = 0; i < nq; ++i) {
    const auto* qi = reinterpret_cast<const long long*>(q + 4 * i);
    const __m512i a0 = _mm512_set1_epi64(qi[0]), a1 = _mm512_set1_epi64(qi[1]);
    const __m512i a2 = _mm512_set1_epi64(qi[2]), a3 = _mm512_set1_epi64(qi[3]);
    __m512i b1 = far, b2 = far, idx = _mm512_set1_epi64(-1);
    for (size_t b = 0; b < nb; ++b) {
      const uint64_t* t = blocks + 32 * b;
      __m512i d = _mm512_popcnt_epi64(_mm512_xor_si512(a0, _mm512_loadu_si512(t)));
      d = _mm512_add_epi64(d, _mm512_popcnt_epi64(_mm512_xor_si512(a1, _mm512_loadu_si512(t + 8))));
      d = _mm512_add_epi64(d,
                           _mm512_popcnt_epi64(_mm512_xor_si512(a2, _mm512_loadu_si512(t + 16))));
      d = _mm512_add_epi64(d,
                           _mm512_popcnt_epi64(_mm512_xor_si512(a3, _mm512_loadu_si512(t + 24))));
      if (b + 1 == nb)
        d = _mm512_mask_blend_epi64(tail, far, d);
      // (The masked forms with every lane set: the plain ones pass an
      // undefined vector that GCC 12 warns about.)
      const __mmask8 nearer = _mm512_cmplt_epi64_mask(d, b1);
      b2 = _mm512_mask_min_epi64(b2, 0xFF, b2, _mm512_mask_max_epi64(d, 0xFF, b1, d));
      b1 = _mm512_mask_min_epi64(b1, 0xFF, b1, d);
      idx = _mm512_mask_blend_epi64(
          nearer, idx, _mm512_add_epi64(lanes, _mm512_set1_epi64(8 * static_cast<long long>(b))));
    }
    alignas(64) long long v1[8], v2[8], vi[8];
    _mm512_store_si512(v1, b1);
    _mm512_store_si512(v2, b2);
    _mm512_store_si512(vi, idx);
    // Merge the lanes as the scalar search would have met them: on a tie
    // the lower index is the nearest and the tie is also the second.
    int d1 = 1 << 20, d2 = 1 << 20, best = -1;
    for (int l = 0; l < 8; ++l) {
      const int x = static_cast<int>(v1[l]), y = static_cast<int>(v2[l]);
      const int k = static_cast<int>(vi[l]);
      if (x < d1) {
        d2 = std::min(d1, y);
        d1 = x;
        best = k;
      } else if (x == d1) {
        d2 = x;
        if (k >= 0 && (best < 0 || k < best))
          best = k;
      } else {
        d2 = std::min(d2, x);
      }
    }
    out[i] = Nearest2{best, d1, d2};
  }
}

bool has_avx512_popcount() {
  static const bool yes =
      __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vpopcntdq");
  return yes;
}
#endif

// Two nearest template descriptors of each query: `t` packed, `blocks` the
// same as blocked().
void knn2(const uint64_t* q, size_t nq, const uint64_t* t, const uint64_t* blocks, size_t nt,
          Nearest2* out) {
#if defined(__x86_64__) && defined(__GNUC__)
  if (has_avx512_popcount()) {
    knn2_avx512(q, nq, blocks, nt, out);
    return;
  }
  static const bool has_popcnt = __builtin_cpu_supports("popcnt");
  if (has_popcnt) {
    knn2_popcnt(q, nq, t, nt, out);
    return;
  }
#else
  (void)blocks;
#endif
  knn2_body(q, nq, t, nt, out);
}

// Hamming distances of the descriptor pairs (query i, template j).
inline void hamming_pairs_body(const uint64_t* q, const uint64_t* t,
                               const std::vector<std::pair<int, int>>& pairs, int* out) {
  for (size_t k = 0; k < pairs.size(); ++k) {
    const uint64_t* a = q + 4 * static_cast<size_t>(pairs[k].first);
    const uint64_t* b = t + 4 * static_cast<size_t>(pairs[k].second);
    out[k] = __builtin_popcountll(a[0] ^ b[0]) + __builtin_popcountll(a[1] ^ b[1]) +
             __builtin_popcountll(a[2] ^ b[2]) + __builtin_popcountll(a[3] ^ b[3]);
  }
}

#if defined(__x86_64__) && defined(__GNUC__)
__attribute__((target("popcnt"))) void hamming_pairs_popcnt(
    const uint64_t* q, const uint64_t* t, const std::vector<std::pair<int, int>>& pairs, int* out) {
  hamming_pairs_body(q, t, pairs, out);
}
#endif

void hamming_pairs(const uint64_t* q, const uint64_t* t,
                   const std::vector<std::pair<int, int>>& pairs, int* out) {
#if defined(__x86_64__) && defined(__GNUC__)
  static const bool has_popcnt = __builtin_cpu_supports("popcnt");
  if (has_popcnt) {
    hamming_pairs_popcnt(q, t, pairs, out);
    return;
  }
#endif
  hamming_pairs_body(q, t, pairs, out);
}

std::vector<uint64_t> pack(const cv::Mat& desc) {
  std::vector<uint64_t> v(static_cast<size_t>(desc.rows) * 4);
  for (int r = 0; r < desc.rows; ++r)
    std::memcpy(&v[static_cast<size_t>(r) * 4], desc.ptr(r), 32);
  return v;
}

// Packed descriptors regrouped by eight: block b holds word w of descriptor
// 8 b + l at 32 b + 8 w + l (zeros past the last descriptor).
std::vector<uint64_t> blocked(const std::vector<uint64_t>& packed) {
  const size_t n = packed.size() / 4, nb = (n + 7) / 8;
  std::vector<uint64_t> v(nb * 32, 0);
  for (size_t j = 0; j < n; ++j)
    for (size_t w = 0; w < 4; ++w)
      v[32 * (j / 8) + 8 * w + j % 8] = packed[4 * j + w];
  return v;
}

// ORB's patch size: a keypoint found at pyramid scale s has size kPatch * s.
constexpr double kPatch = 31.0;

// ORB reports a keypoint found at a pyramid level of scale s as that level's
// pixel times s; the pyramid's resizing puts the pixel's centre 0.5 (s - 1)
// further along both axes (pixel centres at integer coordinates).
cv::Point2f centred(const cv::KeyPoint& kp) {
  const auto b = static_cast<float>(0.5 * (kp.size / kPatch - 1.0));
  return {kp.pt.x + b, kp.pt.y + b};
}

// Keep `n` of `kps`, spread over a grid of square cells (`grid` across the
// longer side of `size`): each cell first takes its share, strongest first,
// then the strongest of the rest fill the budget.
std::vector<cv::KeyPoint> spread(std::vector<cv::KeyPoint> kps, size_t n, int grid, cv::Size size) {
  if (kps.size() <= n)
    return kps;
  std::stable_sort(kps.begin(), kps.end(), [](const cv::KeyPoint& a, const cv::KeyPoint& b) {
    return a.response > b.response;
  });
  const double cell = static_cast<double>(std::max(size.width, size.height)) / grid;
  const int cols = std::max(1, static_cast<int>(std::ceil(size.width / cell)));
  const int rows = std::max(1, static_cast<int>(std::ceil(size.height / cell)));
  const size_t share =
      (n + static_cast<size_t>(cols * rows) - 1) / static_cast<size_t>(cols * rows);
  std::vector<size_t> count(static_cast<size_t>(cols * rows), 0);
  std::vector<bool> taken(kps.size(), false);
  std::vector<cv::KeyPoint> out;
  out.reserve(n);
  for (size_t i = 0; i < kps.size() && out.size() < n; ++i) {
    const int cx = std::clamp(static_cast<int>(kps[i].pt.x / cell), 0, cols - 1);
    const int cy = std::clamp(static_cast<int>(kps[i].pt.y / cell), 0, rows - 1);
    size_t& c =
        count[static_cast<size_t>(cy) * static_cast<size_t>(cols) + static_cast<size_t>(cx)];
    if (c < share) {
      ++c;
      taken[i] = true;
      out.push_back(kps[i]);
    }
  }
  for (size_t i = 0; i < kps.size() && out.size() < n; ++i)
    if (!taken[i])
      out.push_back(kps[i]);
  return out;
}

// Similarity that moves points to mean 0 and mean distance sqrt(2) (for the
// conditioning of the homography fit).
cv::Matx33d normaliser(const std::vector<cv::Point2d>& p) {
  cv::Point2d m(0, 0);
  for (const auto& q : p)
    m += q;
  m *= 1.0 / static_cast<double>(p.size());
  double d = 0;
  for (const auto& q : p)
    d += std::hypot(q.x - m.x, q.y - m.y);
  d /= static_cast<double>(p.size());
  const double s = d > 0 ? std::sqrt(2.0) / d : 1.0;
  return {s, 0, -s * m.x, 0, s, -s * m.y, 0, 0, 1};
}

// Weighted, robust least-squares homography t -> u from the starting guess
// h: Gauss-Newton on the reprojection error in the image, each pair's error
// divided by its sigma_i; Tukey's biweight with cut-off `cut` (in sigmas)
// down-weights and then drops the pairs that fit badly. Returns false (h
// unchanged) when the system is degenerate.
bool refine_homography(const std::vector<cv::Point2d>& t, const std::vector<cv::Point2d>& u,
                       const std::vector<double>& sigma, double cut, int iterations,
                       cv::Matx33d& h) {
  if (t.size() < 8)
    return false;
  const cv::Matx33d nt = normaliser(t), nu = normaliser(u);
  const double su = nu(0, 0);  // normalised image units per px
  cv::Matx33d hn = nu * h * nt.inv();
  if (!(std::abs(hn(2, 2)) > 1e-12))
    return false;
  hn *= 1.0 / hn(2, 2);
  std::vector<cv::Point2d> tn(t.size()), un(u.size());
  for (size_t i = 0; i < t.size(); ++i) {
    tn[i] = apply_h(nt, t[i]);
    un[i] = apply_h(nu, u[i]);
  }
  const double cut2 = cut * cut;
  for (int it = 0; it < iterations; ++it) {
    Eigen::Matrix<double, 8, 8> a = Eigen::Matrix<double, 8, 8>::Zero();
    Eigen::Matrix<double, 8, 1> b = Eigen::Matrix<double, 8, 1>::Zero();
    int used = 0;
    for (size_t i = 0; i < tn.size(); ++i) {
      const double x = tn[i].x, y = tn[i].y;
      const double z = hn(2, 0) * x + hn(2, 1) * y + 1.0;
      if (!(z > 1e-9))
        continue;
      const double pu = (hn(0, 0) * x + hn(0, 1) * y + hn(0, 2)) / z;
      const double pv = (hn(1, 0) * x + hn(1, 1) * y + hn(1, 2)) / z;
      const double ru = pu - un[i].x, rv = pv - un[i].y;
      const double s2 = sigma[i] * sigma[i] * su * su;
      const double e2 = (ru * ru + rv * rv) / s2;
      if (e2 >= cut2)
        continue;
      const double k = 1.0 - e2 / cut2;
      const double w = k * k / s2;
      Eigen::Matrix<double, 2, 8> j;
      j << x / z, y / z, 1 / z, 0, 0, 0, -pu * x / z, -pu * y / z,  //
          0, 0, 0, x / z, y / z, 1 / z, -pv * x / z, -pv * y / z;
      a.noalias() += w * j.transpose() * j;
      b.noalias() += w * j.transpose() * Eigen::Vector2d(ru, rv);
      ++used;
    }
    if (used < 8)
      return false;
    const Eigen::LDLT<Eigen::Matrix<double, 8, 8>> ldlt(a);
    if (ldlt.info() != Eigen::Success)
      return false;
    const Eigen::Matrix<double, 8, 1> d = ldlt.solve(-b);
    if (!d.allFinite())
      return false;
    cv::Matx33d next = hn;
    for (int k = 0; k < 8; ++k)
      next(k / 3, k % 3) += d(k);
    hn = next;
    if (d.norm() < 1e-7)  // normalised units: ~1e-5 px
      break;
  }
  h = nu.inv() * hn * nt;
  h *= 1.0 / h(2, 2);
  return true;
}

// Robust spread of the residuals |h(t) - u| / sigma: their median over that
// of the norm of a 2-d unit Gaussian, sqrt(2 ln 2); per axis, in px at the
// finest level (0 without residuals).
double robust_spread(const std::vector<cv::Point2f>& t, const std::vector<cv::Point2f>& u,
                     const std::vector<double>& sigma, const cv::Matx33d& h) {
  std::vector<double> e(t.size());
  for (size_t i = 0; i < t.size(); ++i) {
    const cv::Point2d q = apply_h(h, t[i]);
    e[i] = std::hypot(q.x - u[i].x, q.y - u[i].y) / sigma[i];
  }
  if (e.empty())
    return 0;
  std::nth_element(e.begin(), e.begin() + static_cast<std::ptrdiff_t>(e.size() / 2), e.end());
  return e[e.size() / 2] / std::sqrt(2 * std::log(2.0));
}

// Gauss-Newton refinement of the pose (rvec, tvec: object -> camera) on the
// reprojection error of `obj` at `img` through the pinhole `k` (no
// distortion: the points are undistorted). Returns false (pose unchanged) when
// the system is degenerate.
bool refine_pose(const std::vector<cv::Point3f>& obj, const std::vector<cv::Point2f>& img,
                 const cv::Matx33d& k, cv::Mat& rvec, cv::Mat& tvec, int iterations) {
  cv::Matx33d r;
  cv::Rodrigues(rvec, r);
  cv::Vec3d t(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
  const double fx = k(0, 0), sk = k(0, 1), cx = k(0, 2), fy = k(1, 1), cy = k(1, 2);
  for (int it = 0; it < iterations; ++it) {
    Eigen::Matrix<double, 6, 6> a = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
    for (size_t i = 0; i < obj.size(); ++i) {
      const cv::Vec3d rx = r * cv::Vec3d(obj[i].x, obj[i].y, obj[i].z);
      const cv::Vec3d p = rx + t;
      if (!(p[2] > 1e-9))
        return false;
      const double iz = 1.0 / p[2];
      const double u = fx * p[0] * iz + sk * p[1] * iz + cx, v = fy * p[1] * iz + cy;
      Eigen::Matrix<double, 2, 3> dp;                              // d(u, v) / dP
      dp << fx * iz, sk * iz, -(fx * p[0] + sk * p[1]) * iz * iz,  //
          0, fy * iz, -fy * p[1] * iz * iz;
      // P = exp([w]x) R X + t: dP/dw = -[R X]x, dP/dt = I.
      Eigen::Matrix<double, 3, 6> dx;
      dx << 0, rx[2], -rx[1], 1, 0, 0,  //
          -rx[2], 0, rx[0], 0, 1, 0,    //
          rx[1], -rx[0], 0, 0, 0, 1;
      const Eigen::Matrix<double, 2, 6> j = dp * dx;
      const Eigen::Vector2d e(u - img[i].x, v - img[i].y);
      a.noalias() += j.transpose() * j;
      b.noalias() += j.transpose() * e;
    }
    const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(a);
    if (ldlt.info() != Eigen::Success)
      return false;
    const Eigen::Matrix<double, 6, 1> d = ldlt.solve(-b);
    if (!d.allFinite())
      return false;
    cv::Matx33d dr;
    cv::Rodrigues(cv::Vec3d(d(0), d(1), d(2)), dr);
    r = dr * r;
    t += cv::Vec3d(d(3), d(4), d(5));
    if (d.norm() < 1e-12)
      break;
  }
  cv::Vec3d rv;
  cv::Rodrigues(r, rv);
  rvec = (cv::Mat_<double>(3, 1) << rv[0], rv[1], rv[2]);
  tvec = (cv::Mat_<double>(3, 1) << t[0], t[1], t[2]);
  return true;
}

// Local scale of the homography at template point t: image px per template
// px, the square root of its Jacobian's determinant, det(h) / w^3 with w the
// third coordinate of h (t, 1).
double local_scale(const cv::Matx33d& h, const cv::Point2d& t) {
  const double w = h(2, 0) * t.x + h(2, 1) * t.y + h(2, 2);
  return std::sqrt(std::abs(cv::determinant(h) / (w * w * w)));
}

// Guided matching: image keypoints (undistorted px, pyramid scale,
// descriptor) bucketed in square cells, stored cell after cell, and matched
// to the template features a homography puts near them.
class GuidedMatcher {
 public:
  // `cell`: the cells' side, px; `margin`: how far outside the image a
  // template feature is still looked for, px (>= the largest search radius).
  GuidedMatcher(const std::vector<cv::Point2f>& pts, const std::vector<float>& scale,
                const std::vector<uint64_t>& packed, cv::Size image, double cell, double margin)
      : pts_(pts),
        scale_(scale),
        packed_(packed),
        cell_(cell),
        bounds_(-margin, -margin, image.width + 2 * margin, image.height + 2 * margin),
        cols_(static_cast<int>(std::ceil(bounds_.width / cell)) + 1),
        rows_(static_cast<int>(std::ceil(bounds_.height / cell)) + 1),
        start_(static_cast<size_t>(cols_ * rows_) + 1, 0) {
    std::vector<int> cell_of_kp(pts.size(), -1);
    for (size_t i = 0; i < pts.size(); ++i) {
      int cx, cy;
      if (cell_of(pts[i], cx, cy)) {
        cell_of_kp[i] = cy * cols_ + cx;
        ++start_[static_cast<size_t>(cell_of_kp[i]) + 1];
      }
    }
    for (size_t c = 1; c < start_.size(); ++c)
      start_[c] += start_[c - 1];
    kp_.resize(static_cast<size_t>(start_.back()));
    pt_.resize(kp_.size());
    sc_.resize(kp_.size());
    std::vector<int> fill(start_.begin(), start_.end() - 1);
    for (size_t i = 0; i < pts.size(); ++i)
      if (cell_of_kp[i] >= 0) {
        const auto k = static_cast<size_t>(fill[static_cast<size_t>(cell_of_kp[i])]++);
        kp_[k] = static_cast<int>(i);
        pt_[k] = pts[i];
        sc_[k] = scale[i];
      }
  }

  // For each image keypoint, the template feature (`t` template px, `ts`
  // pyramid scale in template px, `td` packed descriptors) that `h` puts
  // within `r` px of it, found at a pyramid scale within a factor 2 of the
  // one `h` shows it at, nearest in descriptor and at most `max_ham` bits
  // away. Out: the pairs' template and image points and their localisation
  // scale (image px, 1 at the finest level: the image feature's level pixel
  // and the template feature's as seen in the image, combined).
  void match(const cv::Matx33d& h, double r, const std::vector<cv::Point2f>& t,
             const std::vector<float>& ts, const std::vector<uint64_t>& td, int max_ham,
             double top_scale, std::vector<cv::Point2d>& out_t, std::vector<cv::Point2d>& out_u,
             std::vector<double>& out_sigma) const {
    cand_.clear();
    const double r2 = r * r;
    const double det = cv::determinant(h);
    for (size_t j = 0; j < t.size(); ++j) {
      const cv::Vec3d q3 = h * cv::Vec3d(t[j].x, t[j].y, 1);
      if (!(q3[2] > 0))
        continue;
      // Its scale as seen in the image (local_scale()); no candidate if the
      // range allowed misses the image's pyramid.
      const double expect = ts[j] * std::sqrt(std::abs(det / (q3[2] * q3[2] * q3[2])));
      const double lo = 0.5 * expect, hi = 2.0 * expect;
      if (hi < 1.0 || lo > top_scale)
        continue;
      const cv::Point2d q(q3[0] / q3[2], q3[1] / q3[2]);
      if (!bounds_.contains(q))
        continue;
      // The cells the disc of radius r around q touches; a row of them is
      // contiguous.
      int x0, y0, x1, y1;
      cell_of(q - cv::Point2d(r, r), x0, y0);
      cell_of(q + cv::Point2d(r, r), x1, y1);
      x0 = std::max(0, x0);
      y0 = std::max(0, y0);
      x1 = std::min(cols_ - 1, x1);
      y1 = std::min(rows_ - 1, y1);
      for (int yy = y0; yy <= y1; ++yy)
        for (int k = start_[static_cast<size_t>(yy) * static_cast<size_t>(cols_) +
                            static_cast<size_t>(x0)],
                 e = start_[static_cast<size_t>(yy * cols_ + x1) + 1];
             k < e; ++k) {
          const auto uk = static_cast<size_t>(k);
          const double dx = pt_[uk].x - q.x, dy = pt_[uk].y - q.y;
          if (dx * dx + dy * dy > r2 || sc_[uk] < lo || sc_[uk] > hi)
            continue;
          cand_.emplace_back(kp_[uk], static_cast<int>(j));
        }
    }
    dist_.resize(cand_.size());
    hamming_pairs(packed_.data(), td.data(), cand_, dist_.data());
    best_j_.assign(pts_.size(), -1);
    best_d_.assign(pts_.size(), max_ham + 1);
    for (size_t k = 0; k < cand_.size(); ++k) {
      const auto ui = static_cast<size_t>(cand_[k].first);
      if (dist_[k] < best_d_[ui]) {
        best_d_[ui] = dist_[k];
        best_j_[ui] = cand_[k].second;
      }
    }
    out_t.clear();
    out_u.clear();
    out_sigma.clear();
    for (size_t i = 0; i < pts_.size(); ++i) {
      if (best_j_[i] < 0)
        continue;
      const auto j = static_cast<size_t>(best_j_[i]);
      out_t.emplace_back(t[j]);
      out_u.emplace_back(pts_[i]);
      const double si = scale_[i], st = ts[j] * local_scale(h, t[j]);
      out_sigma.push_back(std::sqrt(0.5 * (si * si + st * st)));
    }
  }

 private:
  bool cell_of(const cv::Point2d& p, int& cx, int& cy) const {
    cx = static_cast<int>(std::floor((p.x - bounds_.x) / cell_));
    cy = static_cast<int>(std::floor((p.y - bounds_.y) / cell_));
    return cx >= 0 && cy >= 0 && cx < cols_ && cy < rows_;
  }

  const std::vector<cv::Point2f>& pts_;
  const std::vector<float>& scale_;
  const std::vector<uint64_t>& packed_;
  double cell_;
  cv::Rect2d bounds_;
  int cols_, rows_;
  std::vector<int> start_;  // cell c holds entries start_[c] .. start_[c + 1] - 1
  std::vector<int> kp_;     // entry -> image keypoint
  std::vector<cv::Point2f> pt_;
  std::vector<float> sc_;
  // Scratch of match().
  mutable std::vector<std::pair<int, int>> cand_;  // (image keypoint, template feature)
  mutable std::vector<int> dist_, best_j_, best_d_;
};

}  // namespace

CameraModel load_camera_yaml(const std::string& path) {
  cv::FileStorage fs;
  try {
    if (!fs.open(path, cv::FileStorage::READ))
      throw std::runtime_error("cannot open");
  } catch (const std::exception& e) {
    throw std::runtime_error("camera file '" + path + "': cannot read (" + e.what() + ")");
  }
  CameraModel cam;
  cv::Mat k, d;
  // OpenCV throws its own exception for nodes it cannot read as a matrix or a number (e.g. a
  // negative size): say which file, as for every other problem of the file.
  auto read = [&](const char* what, const auto& fn) {
    try {
      fn();
    } catch (const cv::Exception& e) {
      throw std::runtime_error("camera file '" + path + "': cannot read " + what + " (" + e.err +
                               ")");
    }
  };
  // A matrix node's declared size is checked before OpenCV allocates it: a corrupt "cols"
  // would otherwise ask for gigabytes.
  auto check_size = [&](const cv::FileNode& node, const char* name) {
    if (!node.isMap())
      return;
    const double rows = node["rows"].real(), cols = node["cols"].real();
    if (!(rows >= 1 && cols >= 1 && rows * cols <= 16))
      throw std::runtime_error("camera file '" + path + "': " + name + " declares " +
                               std::to_string(rows) + " x " + std::to_string(cols) +
                               " numbers (at most 16 expected)");
  };
  // The first of the names the tools write a matrix under (OpenCV's samples, ROS, ours).
  auto read_matrix = [&](std::initializer_list<const char*> names, cv::Mat* m) {
    read(*names.begin(), [&] {
      for (const char* name : names) {
        if (!fs[name].empty()) {
          check_size(fs[name], name);
          fs[name] >> *m;
          break;
        }
      }
    });
  };
  read_matrix({"camera_matrix", "K", "M1", "cameraMatrix"}, &k);
  read_matrix({"distortion_coefficients", "D", "D1", "distCoeffs"}, &d);
  if (k.empty() || k.rows != 3 || k.cols != 3)
    throw std::runtime_error("camera file '" + path + "': no 3x3 camera_matrix");
  k.convertTo(k, CV_64F);
  cam.k = cv::Matx33d(k);
  if (!(cam.k(0, 0) > 0 && cam.k(1, 1) > 0 && cv::checkRange(cv::Mat(cam.k)) && cam.k(2, 2) == 1.0))
    throw std::runtime_error("camera file '" + path +
                             "': camera_matrix is not a valid intrinsic matrix");
  if (!d.empty()) {
    d.convertTo(d, CV_64F);
    d = d.reshape(1, 1);
    const int n = d.cols;
    if (!(n == 4 || n == 5 || n == 8 || n == 12 || n == 14) || !cv::checkRange(d))
      throw std::runtime_error(
          "camera file '" + path +
          "': distortion_coefficients must be 4, 5, 8, 12 or 14 finite numbers");
    cam.dist = d;
  }
  read("image_width / image_height", [&] {
    if (!fs["image_width"].empty())
      fs["image_width"] >> cam.width_px;
    if (!fs["image_height"].empty())
      fs["image_height"] >> cam.height_px;
  });
  if (cam.width_px < 0 || cam.height_px < 0)
    throw std::runtime_error("camera file '" + path + "': image_width and image_height must be " +
                             ">= 0 (0 = any), got " + std::to_string(cam.width_px) + " x " +
                             std::to_string(cam.height_px));
  return cam;
}

PanelDetector::PanelDetector(const triton::config::PanelDetectorConfig& config,
                             const cv::Mat& template_image, std::optional<CameraModel> camera)
    : cfg_(config), camera_(std::move(camera)) {
  require(cfg_.orb_features() >= 50, "orb_features", cfg_.orb_features(), "must be >= 50");
  require(cfg_.orb_scale_factor() > 1.0, "orb_scale_factor", cfg_.orb_scale_factor(),
          "must be > 1");
  require(cfg_.orb_levels() >= 1, "orb_levels", cfg_.orb_levels(), "must be >= 1");
  require(cfg_.template_octaves() >= 1, "template_octaves", cfg_.template_octaves(),
          "must be >= 1");
  require(cfg_.ratio() > 0 && cfg_.ratio() <= 1, "ratio", cfg_.ratio(), "must be in (0, 1]");
  require(cfg_.ransac_px() > 0, "ransac_px", cfg_.ransac_px(), "must be > 0");
  require(cfg_.min_inliers() >= 4, "min_inliers", cfg_.min_inliers(), "must be >= 4");
  require(cfg_.max_skew() >= 1, "max_skew", cfg_.max_skew(), "must be >= 1");
  require(cfg_.panel_width_m() > 0, "panel_width_m", cfg_.panel_width_m(), "must be > 0");
  require(cfg_.panel_height_m() > 0, "panel_height_m", cfg_.panel_height_m(), "must be > 0");
  require(cfg_.pixel_sigma_px() > 0, "pixel_sigma_px", cfg_.pixel_sigma_px(), "must be > 0");
  require(cfg_.template_grid() >= 1, "template_grid", cfg_.template_grid(), "must be >= 1");
  require(cfg_.guided_features() >= 50, "guided_features", cfg_.guided_features(), "must be >= 50");
  require(cfg_.guided_radius_px() > 0, "guided_radius_px", cfg_.guided_radius_px(), "must be > 0");
  require(cfg_.guided_max_hamming() >= 1 && cfg_.guided_max_hamming() <= 256, "guided_max_hamming",
          cfg_.guided_max_hamming(), "must be in [1, 256]");
  require(cfg_.refine_px() > 0, "refine_px", cfg_.refine_px(), "must be > 0");
  require(cfg_.min_corner_angle_deg() >= 0 && cfg_.min_corner_angle_deg() < 90,
          "min_corner_angle_deg", cfg_.min_corner_angle_deg(), "must be in [0, 90)");
  require(cfg_.max_pose_deviation_px() > 0, "max_pose_deviation_px", cfg_.max_pose_deviation_px(),
          "must be > 0");
  if (template_image.empty() || template_image.depth() != CV_8U || template_image.cols < 32 ||
      template_image.rows < 32)
    throw std::invalid_argument("template: must be an 8-bit image of at least 32x32 px");
  if (camera_) {
    const auto& k = camera_->k;
    if (!(k(0, 0) > 0 && k(1, 1) > 0))
      throw std::invalid_argument("camera: focal lengths must be > 0");
  }
  const cv::Mat tpl = to_grey(template_image);
  tpl_size_ = tpl.size();
  orb_ = cv::ORB::create(static_cast<int>(cfg_.orb_features()),
                         static_cast<float>(cfg_.orb_scale_factor()),
                         static_cast<int>(cfg_.orb_levels()), 31, 0, 2, cv::ORB::HARRIS_SCORE, 31,
                         static_cast<int>(cfg_.orb_fast_threshold()));
  match_ = extract_template(tpl, cfg_.template_features(), 0);
  guide_ = extract_template(tpl, cfg_.guided_features(), static_cast<int>(cfg_.template_grid()));
  if (match_.points.size() < cfg_.min_inliers())
    throw std::invalid_argument("template: only " + std::to_string(match_.points.size()) +
                                " ORB features; a texture-rich image is needed");
}

PanelDetector::TemplateFeatures PanelDetector::extract_template(const cv::Mat& tpl, uint32_t budget,
                                                                int grid) const {
  // Template features at full size and at successive halvings, so that a
  // panel far away (small in the image) still finds its scale; `budget`
  // over the octaves in proportion to their scale.
  TemplateFeatures out;
  const int octaves = static_cast<int>(cfg_.template_octaves());
  double weight_sum = 0;
  for (int o = 0; o < octaves; ++o)
    weight_sum += std::pow(0.5, o);
  std::vector<cv::Mat> descs;
  for (int o = 0; o < octaves; ++o) {
    const double s = std::pow(0.5, o);
    cv::Mat img;
    if (o == 0) {
      img = tpl;
    } else {
      cv::resize(tpl, img, cv::Size(), s, s, cv::INTER_AREA);
    }
    if (img.cols < 64 || img.rows < 64)
      break;
    const int n = std::max(50, static_cast<int>(budget * s / weight_sum));
    std::vector<cv::KeyPoint> kps;
    cv::Mat d;
    if (grid <= 0) {
      // ORB's own choice: the strongest of each pyramid level.
      auto orb = cv::ORB::create(
          n, static_cast<float>(cfg_.orb_scale_factor()), static_cast<int>(cfg_.orb_levels()), 31,
          0, 2, cv::ORB::HARRIS_SCORE, 31, static_cast<int>(cfg_.orb_fast_threshold()));
      orb->detectAndCompute(img, cv::noArray(), kps, d);
    } else {
      // Detect a few times the budget; keep ORB's budget per pyramid level
      // (a geometric series over the levels), each level's spread over the
      // grid's cells.
      auto orb = cv::ORB::create(
          4 * n, static_cast<float>(cfg_.orb_scale_factor()), static_cast<int>(cfg_.orb_levels()),
          31, 0, 2, cv::ORB::HARRIS_SCORE, 31, static_cast<int>(cfg_.orb_fast_threshold()));
      orb->detect(img, kps);
      const int levels = static_cast<int>(cfg_.orb_levels());
      const double f = 1.0 / cfg_.orb_scale_factor();
      double per = n * (1 - f) / (1 - std::pow(f, levels));
      std::vector<std::vector<cv::KeyPoint>> by_level(static_cast<size_t>(levels));
      for (const auto& kp : kps)
        by_level[static_cast<size_t>(std::clamp(kp.octave, 0, levels - 1))].push_back(kp);
      kps.clear();
      int left = n;
      for (int l = 0; l < levels; ++l) {
        const int level_budget =
            l + 1 < levels ? static_cast<int>(std::lround(per)) : std::max(0, left);
        left -= level_budget;
        per *= f;
        const auto kept = spread(std::move(by_level[static_cast<size_t>(l)]),
                                 static_cast<size_t>(std::max(0, level_budget)), grid, img.size());
        kps.insert(kps.end(), kept.begin(), kept.end());
      }
      orb->compute(img, kps, d);
    }
    for (const auto& kp : kps) {
      // As centred(), for the level's scale times the octave's.
      const double sc = kp.size / kPatch / s, b = 0.5 * (sc - 1);
      out.points.emplace_back(static_cast<float>(kp.pt.x / s + b),
                              static_cast<float>(kp.pt.y / s + b));
      out.scale.push_back(static_cast<float>(kp.size / kPatch / s));
    }
    if (!d.empty())
      descs.push_back(d);
  }
  cv::Mat all;
  if (!descs.empty())
    cv::vconcat(descs, all);
  if (!all.empty() && (all.type() != CV_8U || all.cols != 32))
    throw std::invalid_argument("template: unexpected ORB descriptor layout");
  out.packed = pack(all);
  out.blocks = blocked(out.packed);
  return out;
}

PanelDetection PanelDetector::detect(const cv::Mat& image) const {
  PanelDetection out;
  if (image.empty() || image.depth() != CV_8U) {
    out.detail = "empty or non-8-bit image";
    return out;
  }
  const cv::Mat grey = to_grey(image);
  std::vector<cv::KeyPoint> kps;
  cv::Mat desc;
  orb_->detectAndCompute(grey, cv::noArray(), kps, desc);
  out.keypoints = static_cast<int>(kps.size());
  if (kps.size() < cfg_.min_inliers()) {
    out.detail = "too few image features (" + std::to_string(kps.size()) + ")";
    return out;
  }
  // Ratio test on the two nearest template descriptors.
  const std::vector<uint64_t> qp = pack(desc);
  std::vector<Nearest2> nn(static_cast<size_t>(desc.rows));
  knn2(qp.data(), nn.size(), match_.packed.data(), match_.blocks.data(), match_.points.size(),
       nn.data());
  std::vector<cv::Point2f> tp;
  tp.reserve(nn.size());
  const double ratio = cfg_.ratio();
  for (size_t i = 0; i < nn.size(); ++i) {
    if (nn[i].index < 0 || nn[i].d1 >= ratio * nn[i].d2)
      continue;
    tp.push_back(match_.points[static_cast<size_t>(nn[i].index)]);
  }
  out.matches = static_cast<int>(tp.size());
  if (tp.size() < cfg_.min_inliers()) {
    out.detail = "too few matches (" + std::to_string(tp.size()) + ")";
    return out;
  }
  // With a camera, fit the homography in undistorted pixels (a plane maps by
  // a homography only without distortion). All keypoints: the guided
  // matching below uses those that failed the ratio test too.
  std::vector<cv::Point2f> kraw(kps.size());
  for (size_t i = 0; i < kps.size(); ++i)
    kraw[i] = centred(kps[i]);
  std::vector<cv::Point2f> ku = kraw;
  if (camera_ && !camera_->dist.empty())
    cv::undistortPoints(kraw, ku, camera_->k, camera_->dist, cv::noArray(), camera_->k);
  std::vector<cv::Point2f> iu;
  iu.reserve(tp.size());
  for (size_t i = 0; i < nn.size(); ++i)
    if (nn[i].index >= 0 && nn[i].d1 < ratio * nn[i].d2)
      iu.push_back(ku[i]);
  std::vector<unsigned char> mask;
  cv::Mat hm = cv::findHomography(tp, iu, cv::RANSAC, cfg_.ransac_px(), mask, 2000, 0.995);
  if (hm.empty()) {
    out.detail = "no homography";
    return out;
  }
  cv::Matx33d h(hm);
  const int ransac_inliers = static_cast<int>(std::count(mask.begin(), mask.end(), 1));
  if (ransac_inliers < static_cast<int>(cfg_.min_inliers())) {
    out.inliers = ransac_inliers;
    out.detail = "too few inliers (" + std::to_string(ransac_inliers) + ")";
    return out;
  }
  // Guided matching and refit. The RANSAC homography is fitted on the
  // features that passed the ratio test, often bunched on part of the face,
  // and extrapolates poorly to the corners. Each image feature is matched
  // again among the template features this homography puts near it, which
  // finds many more and spread ones; the homography is refitted on all of
  // them, each weighted by its pyramid scale (a feature of a coarse level is
  // localised only to that level's pixel), with a shrinking cut-off so the
  // fit first follows the bulk and then drops the stragglers. A second round
  // of matching with the refitted homography picks up what the first one's
  // extrapolation missed.
  const double radius = cfg_.guided_radius_px();
  const double refine = cfg_.refine_px();
  std::vector<float> kscale(kps.size());
  for (size_t i = 0; i < kps.size(); ++i)
    kscale[i] = static_cast<float>(kps[i].size / kPatch);
  const GuidedMatcher matcher(ku, kscale, qp, grey.size(), std::min(radius, 2.0 * refine),
                              std::max(radius, 2.0 * refine));
  const double top_scale = std::pow(cfg_.orb_scale_factor(), cfg_.orb_levels() - 1.0);
  std::vector<cv::Point2d> gt, gu;
  std::vector<double> gsig;
  auto guided = [&](const cv::Matx33d& hh, double r) {
    matcher.match(hh, r, guide_.points, guide_.scale, guide_.packed,
                  static_cast<int>(cfg_.guided_max_hamming()), top_scale, gt, gu, gsig);
  };
  guided(h, radius);
  // Cut-off halving from the guided radius down to refine_px (px at the
  // finest level), a second round of matching, and the final fit.
  double cut = radius;
  while (refine_homography(gt, gu, gsig, cut, 3, h) && cut > refine)
    cut = std::max(refine, 0.5 * cut);
  cut = refine;
  guided(h, 2.0 * refine);
  refine_homography(gt, gu, gsig, cut, 5, h);
  std::vector<cv::Point2f> tin, iin;
  std::vector<double> tsig;
  for (size_t i = 0; i < gt.size(); ++i) {
    const cv::Point2d q = apply_h(h, gt[i]);
    const double e2 = (q.x - gu[i].x) * (q.x - gu[i].x) + (q.y - gu[i].y) * (q.y - gu[i].y);
    if (e2 > gsig[i] * gsig[i] * cut * cut)
      continue;
    tin.push_back(gt[i]);
    iin.push_back(gu[i]);
    tsig.push_back(gsig[i]);
  }
  out.inliers = static_cast<int>(tin.size());
  // The inliers' reprojection error as a robust RMS: their median error
  // scaled to the RMS of a Gaussian (the RMS itself mostly measures the few
  // stragglers the cut-off still lets in).
  const double noise = robust_spread(tin, iin, tsig, h);
  out.reprojection_px = std::sqrt(2.0) * noise;
  if (tin.size() < cfg_.min_inliers()) {
    out.detail = "too few inliers (" + std::to_string(tin.size()) + ")";
    return out;
  }
  if (out.reprojection_px > cfg_.max_reprojection_px()) {
    out.detail = "reprojection error too large";
    return out;
  }
  // Sanity: the projected template is a convex quadrilateral with the
  // template's orientation, of sensible area and without extreme skew.
  const double w = tpl_size_.width, hh = tpl_size_.height;
  const std::array<cv::Point2d, 4> tc{cv::Point2d(0, 0), cv::Point2d(w, 0), cv::Point2d(w, hh),
                                      cv::Point2d(0, hh)};
  std::array<cv::Point2d, 4> qc;
  for (int i = 0; i < 4; ++i)
    qc[i] = apply_h(h, tc[i]);
  double area = 0, min_angle = 180;
  for (int i = 0; i < 4; ++i) {
    const cv::Point2d a = qc[(i + 1) % 4] - qc[i];
    const cv::Point2d b = qc[(i + 2) % 4] - qc[(i + 1) % 4];
    if (a.x * b.y - a.y * b.x <= 0) {
      out.detail = "homography flips or folds the template";
      return out;
    }
    area += qc[i].x * qc[(i + 1) % 4].y - qc[(i + 1) % 4].x * qc[i].y;
    // Interior angle at corner i + 1, between the sides to its neighbours.
    min_angle = std::min(
        min_angle,
        std::acos(std::clamp(-a.dot(b) / (cv::norm(a) * cv::norm(b)), -1.0, 1.0)) * 180 / M_PI);
  }

  area *= 0.5;
  if (area < cfg_.min_area_px2()) {
    out.detail = "projected template too small";
    return out;
  }
  if (min_angle < cfg_.min_corner_angle_deg()) {
    out.detail = "projected template has a corner sharper than min_corner_angle_deg";
    return out;
  }
  {
    // Local affine part at the template centre.
    const cv::Vec3d c = h * cv::Vec3d(w / 2, hh / 2, 1);
    const double s = c[2];
    cv::Matx22d j;
    for (int r = 0; r < 2; ++r)
      for (int k = 0; k < 2; ++k)
        j(r, k) = (h(r, k) - c[r] / s * h(2, k)) / s;
    cv::Mat sv;
    cv::SVD::compute(cv::Mat(j), sv, cv::SVD::NO_UV);
    const double s0 = sv.at<double>(0), s1 = sv.at<double>(1);
    if (!(s1 > 0) || s0 / s1 > cfg_.max_skew()) {
      out.detail = "homography too skewed";
      return out;
    }
  }
  out.h = h;
  for (int i = 0; i < 4; ++i)
    out.corners_px[i] = qc[i];
  // Pose of the panel in the camera from the inliers (plane Q: z = 0).
  if (camera_) {
    const double sx = cfg_.panel_width_m() / w, sy = cfg_.panel_height_m() / hh;
    // The pose is fitted to the refined homography: the image points are
    // where it puts the inliers' template points (the weighted fit, without
    // the coarse levels' localisation noise). Each IPPE candidate is scored
    // by the RMS error it would have on the measured points: the noise (the
    // inliers' robust spread, on both axes) combined with its weighted RMS
    // distance from the refined homography's prediction. (Not the RMS of
    // the measured points itself, which grows with the inlier cut-off.)
    std::vector<cv::Point3f> obj, obj_all;
    std::vector<cv::Point2f> img, img_all;
    const size_t n = tin.size();
    const size_t step = std::max<size_t>(1, n / cfg_.max_pnp_points());
    for (size_t i = 0; i < n; ++i) {
      obj_all.emplace_back(static_cast<float>((tin[i].x - w / 2) * sx),
                           static_cast<float>((tin[i].y - hh / 2) * sy), 0.0f);
      img_all.push_back(apply_h(h, tin[i]));
      if (i % step == 0) {
        obj.push_back(obj_all.back());
        img.push_back(img_all.back());
      }
    }
    // IPPE gives both poses of the planar ambiguity. Far away their
    // reprojection errors are nearly equal; then prefer the upright panel
    // (z_P along the camera's y axis: the vehicle is passively level).
    std::vector<cv::Mat> rvecs, tvecs;
    cv::Mat rvec, tvec;
    const int nsol = cv::solvePnPGeneric(obj, img, camera_->k, cv::noArray(), rvecs, tvecs, false,
                                         cv::SOLVEPNP_IPPE);
    std::vector<double> errs;
    for (int i = 0; i < nsol; ++i) {
      std::vector<cv::Point2f> proj;
      cv::projectPoints(obj_all, rvecs[static_cast<size_t>(i)], tvecs[static_cast<size_t>(i)],
                        camera_->k, cv::noArray(), proj);
      double wsum = 0, wse = 0;
      for (size_t k = 0; k < n; ++k) {
        const double wk = 1.0 / (tsig[k] * tsig[k]);
        const cv::Point2d q = img_all[k];
        const double dx = proj[k].x - q.x, dy = proj[k].y - q.y;
        wsum += wk;
        wse += wk * (dx * dx + dy * dy);
      }
      errs.push_back(std::sqrt(2 * noise * noise + wse / wsum));
    }
    // Smallest reprojection error wins; within 10 % of each other (the
    // ambiguous case) the more upright pose wins.
    int best = -1;
    double best_err = 0, best_up = 0;
    for (int i = 0; i < nsol; ++i) {
      const auto ui = static_cast<size_t>(i);
      if (tvecs[ui].at<double>(2) <= 0)
        continue;
      cv::Mat rm;
      cv::Rodrigues(rvecs[ui], rm);
      // y_Q = z_P in C is column 1 of R_c_q; upright means it is close to +y_C.
      const double up = rm.at<double>(1, 1);
      const double err = errs.size() > ui ? errs[ui] : 0.0;
      bool take = best < 0;
      if (!take) {
        const bool tie = std::abs(err - best_err) <= 0.1 * std::max(err, best_err);
        take = (tie && cfg_.upright_prior()) ? up > best_up : err < best_err;
      }
      if (take) {
        best = i;
        best_err = err;
        best_up = up;
      }
    }
    // Both IPPE poses explain the image about equally: the tilt is ambiguous.
    bool ambiguous = false;
    double min_cos_view = 1.0;  // most oblique view among the poses that fit
    if (nsol == 2 && errs.size() == 2 && tvecs[0].at<double>(2) > 0 && tvecs[1].at<double>(2) > 0)
      ambiguous = std::abs(errs[0] - errs[1]) <= 0.1 * std::max(errs[0], errs[1]);
    if (ambiguous) {
      for (std::size_t i = 0; i < 2; ++i) {
        cv::Mat rm;
        cv::Rodrigues(rvecs[i], rm);
        const cv::Vec3d ray = cv::normalize(cv::Vec3d(tvecs[i]));
        // z_Q along the ray to the panel: the cosine of the view angle.
        min_cos_view =
            std::min(min_cos_view, rm.at<double>(0, 2) * ray[0] + rm.at<double>(1, 2) * ray[1] +
                                       rm.at<double>(2, 2) * ray[2]);
      }
    }
    if (best >= 0) {
      rvec = rvecs[static_cast<size_t>(best)];
      tvec = tvecs[static_cast<size_t>(best)];
      refine_pose(obj, img, camera_->k, rvec, tvec, 5);
      // Corner geometry with the camera: a rigid view of the panel's
      // rectangle must reproduce the refined homography. One of another
      // aspect ratio, or a fit that is no rigid view of a plane, does not.
      std::vector<cv::Point2f> proj;
      cv::projectPoints(obj_all, rvec, tvec, camera_->k, cv::noArray(), proj);
      double deviation = 0;
      for (size_t k = 0; k < n; ++k)
        deviation += (proj[k].x - img_all[k].x) * (proj[k].x - img_all[k].x) +
                     (proj[k].y - img_all[k].y) * (proj[k].y - img_all[k].y);
      deviation = std::sqrt(deviation / static_cast<double>(n));
      if (deviation > cfg_.max_pose_deviation_px()) {
        std::ostringstream os;
        os << "no rigid view of the panel fits the homography (" << deviation << " px RMS)";
        out.detail = os.str();
        return out;
      }
      cv::Mat rm;
      cv::Rodrigues(rvec, rm);
      Eigen::Matrix3d r_c_q;
      for (int r = 0; r < 3; ++r)
        for (int k = 0; k < 3; ++k)
          r_c_q(r, k) = rm.at<double>(r, k);
      out.r_c_p = r_c_q * r_p_q().transpose();
      out.p_c_p_m = Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
      out.has_pose = true;
      // Corners in the (distorted) image through the camera model.
      std::vector<cv::Point3f> c3;
      c3.reserve(tc.size());
      for (const auto& c : tc)
        c3.emplace_back(static_cast<float>((c.x - w / 2) * sx),
                        static_cast<float>((c.y - hh / 2) * sy), 0.0f);
      std::vector<cv::Point2f> c2;
      cv::projectPoints(c3, rvec, tvec, camera_->k, camera_->dist, c2);
      for (int i = 0; i < 4; ++i)
        out.corners_px[i] = c2[static_cast<size_t>(i)];
      // Homography in image pixels: least squares over the (subsampled)
      // inliers' template points where the pose and the camera model, with
      // its distortion, put them.
      if (!camera_->dist.empty()) {
        std::vector<cv::Point2f> tsub, isub;
        for (size_t i = 0; i < n; i += step)
          tsub.push_back(tin[i]);
        cv::projectPoints(obj, rvec, tvec, camera_->k, camera_->dist, isub);
        std::vector<cv::Point2d> td(tsub.begin(), tsub.end()), id(isub.begin(), isub.end());
        cv::Matx33d hr = h;
        if (refine_homography(td, id, std::vector<double>(td.size(), 1.0), 1e6, 5, hr))
          out.h = hr;
      }
      // Covariance from n inliers with pixel_sigma_px noise on a face of size
      // L at range z, focal f (docs/perception.md):
      //   lateral  ~ z s / (f sqrt n)
      //   range    ~ z^2 s / (f L sqrt n)
      //   tilt about the axes across the line of sight ~ 4 z^2 s / (f L^2 sqrt n)
      //   (foreshortening)
      //   rotation about the line of sight ~ z s / (f L sqrt n)
      // scaled by covariance_factor; the tilt ambiguity also moves the range.
      // The axes are those of the line of sight to the panel, not of the
      // optical axis: a panel off the image centre is seen along its own ray,
      // and its tilt ambiguity (a mirror about that ray) then turns it about
      // an axis that has a component along z_C.
      const double z = out.p_c_p_m.norm();
      const Eigen::Vector3d los = out.p_c_p_m / z;
      const double f = 0.5 * (camera_->k(0, 0) + camera_->k(1, 1));
      // n is the count of RANSAC inliers among the ratio-test matches, the
      // count covariance_factor was tuned with: the guided matches sharpen the
      // fit, but they are many more, picked near the first fit, and their
      // errors at range are mostly shared (the error stays well inside the
      // reported sigma with this n: docs/perception.md).
      const double sq = std::sqrt(static_cast<double>(ransac_inliers));
      const double l = std::min(cfg_.panel_width_m(), cfg_.panel_height_m());
      const double k = cfg_.covariance_factor() * cfg_.pixel_sigma_px();
      double s_tilt = std::max(cfg_.min_sigma_rad(), k * 4 * z * z / (f * l * l * sq));
      if (ambiguous) {
        s_tilt = std::max(s_tilt, cfg_.ambiguous_tilt_sigma_rad());
        out.detail = "ok (tilt ambiguous)";
      }
      const double s_roll = std::max(cfg_.min_sigma_rad(), k * z / (f * l * sq));
      const double s_lat = std::max(cfg_.min_sigma_m(), k * z / (f * sq));
      // Range and tilt trade off through the foreshortening: at a view angle
      // theta, a tilt error d moves the range by z tan(theta) d.
      const double cos_view =
          std::clamp(std::min(-out.r_c_p.col(0).dot(los), min_cos_view), 0.2, 1.0);
      const double tan_view = std::sqrt(1 - cos_view * cos_view) / cos_view;
      const double s_rng =
          std::max(cfg_.min_sigma_m(),
                   std::hypot(k * z * z / (f * l * sq), s_tilt * z * (tan_view + 0.5 * l / z)));
      // R_c_s: the line-of-sight frame S in C (z_S along the ray, x_S across it
      // in the image's horizontal plane, y_S completing it).
      Eigen::Matrix3d r_c_s;
      r_c_s.col(2) = los;
      r_c_s.col(0) = Eigen::Vector3d::UnitY().cross(los).normalized();
      r_c_s.col(1) = los.cross(r_c_s.col(0));
      const Eigen::Vector3d var_p(s_lat * s_lat, s_lat * s_lat, s_rng * s_rng);
      const Eigen::Vector3d var_r(s_tilt * s_tilt, s_tilt * s_tilt, s_roll * s_roll);
      out.covariance.setZero();
      out.covariance.topLeftCorner<3, 3>() = r_c_s * var_p.asDiagonal() * r_c_s.transpose();
      out.covariance.bottomRightCorner<3, 3>() = r_c_s * var_r.asDiagonal() * r_c_s.transpose();
    } else {
      out.detail = "pose: PnP failed";
    }
  }
  out.found = true;
  if (out.detail.empty())
    out.detail = "ok";
  return out;
}

triton::telemetry::DetectionReport PanelDetector::report(const PanelDetection& d, double stamp_s,
                                                         double time_ms) const {
  triton::telemetry::DetectionReport r;
  r.mutable_header()->set_stamp_s(stamp_s);
  r.mutable_header()->set_source("panel_detector");
  r.mutable_header()->set_frame_id("C_front");
  r.set_target(triton::telemetry::DETECTION_TARGET_PANEL);
  r.set_camera_id(triton::common::CAMERA_FRONT);
  r.set_found(d.found);
  r.set_inliers(static_cast<uint32_t>(std::max(0, d.inliers)));
  r.set_residual(d.reprojection_px);
  r.set_time_ms(time_ms);
  r.set_detail(d.detail);
  if (d.found) {
    for (const auto& c : d.corners_px) {
      auto* px = r.add_outline_px();
      px->set_u_px(c.x);
      px->set_v_px(c.y);
    }
  }
  if (d.has_pose) {
    auto* p = r.mutable_t_c_o();
    p->mutable_p_m()->set_x(d.p_c_p_m.x());
    p->mutable_p_m()->set_y(d.p_c_p_m.y());
    p->mutable_p_m()->set_z(d.p_c_p_m.z());
    const Eigen::Quaterniond q(d.r_c_p);
    p->mutable_q()->set_x(q.x());
    p->mutable_q()->set_y(q.y());
    p->mutable_q()->set_z(q.z());
    p->mutable_q()->set_w(q.w());
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j < 6; ++j)
        r.add_covariance(d.covariance(i, j));
  }
  return r;
}

}  // namespace triton::perception

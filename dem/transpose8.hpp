// An 8 x 8 transpose of doubles in AVX-512 registers, for the passes that turn the disks'
// 64-byte records into field-major lanes and back. Shuffles only, so every bit is kept.
#pragma once

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define REGOLITH_HAVE_TRANSPOSE8 1
#include <immintrin.h>

namespace dem {

// GCC 12's unpack intrinsics start from _mm512_undefined_pd(), which -Wmaybe-uninitialized
// takes for a read of an uninitialised value.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
// in[q] is row q; out[k] is column k (element q of out[k] is element k of in[q]).
[[gnu::target("arch=x86-64-v4"), gnu::always_inline]] inline void transpose8(const __m512d* in, __m512d* out) {
  // Pairs of rows interleaved: t0 holds fields 0, 2, 4, 6 of rows 0 and 1, t1 fields 1, 3, 5, 7.
  const __m512d t0 = _mm512_unpacklo_pd(in[0], in[1]), t1 = _mm512_unpackhi_pd(in[0], in[1]);
  const __m512d t2 = _mm512_unpacklo_pd(in[2], in[3]), t3 = _mm512_unpackhi_pd(in[2], in[3]);
  const __m512d t4 = _mm512_unpacklo_pd(in[4], in[5]), t5 = _mm512_unpackhi_pd(in[4], in[5]);
  const __m512d t6 = _mm512_unpacklo_pd(in[6], in[7]), t7 = _mm512_unpackhi_pd(in[6], in[7]);
  // Four rows: u0 holds field 0 of rows 0-3, then field 4 of rows 0-3.
  const __m512i lo = _mm512_setr_epi64(0, 1, 8, 9, 4, 5, 12, 13), hi = _mm512_setr_epi64(2, 3, 10, 11, 6, 7, 14, 15);
  const __m512d u0 = _mm512_permutex2var_pd(t0, lo, t2), u1 = _mm512_permutex2var_pd(t0, hi, t2);
  const __m512d u2 = _mm512_permutex2var_pd(t1, lo, t3), u3 = _mm512_permutex2var_pd(t1, hi, t3);
  const __m512d u4 = _mm512_permutex2var_pd(t4, lo, t6), u5 = _mm512_permutex2var_pd(t4, hi, t6);
  const __m512d u6 = _mm512_permutex2var_pd(t5, lo, t7), u7 = _mm512_permutex2var_pd(t5, hi, t7);
  const __m512i L = _mm512_setr_epi64(0, 1, 2, 3, 8, 9, 10, 11), H = _mm512_setr_epi64(4, 5, 6, 7, 12, 13, 14, 15);
  out[0] = _mm512_permutex2var_pd(u0, L, u4);
  out[4] = _mm512_permutex2var_pd(u0, H, u4);
  out[2] = _mm512_permutex2var_pd(u1, L, u5);
  out[6] = _mm512_permutex2var_pd(u1, H, u5);
  out[1] = _mm512_permutex2var_pd(u2, L, u6);
  out[5] = _mm512_permutex2var_pd(u2, H, u6);
  out[3] = _mm512_permutex2var_pd(u3, L, u7);
  out[7] = _mm512_permutex2var_pd(u3, H, u7);
}
#pragma GCC diagnostic pop

}  // namespace dem
#endif

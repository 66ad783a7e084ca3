// Cross-vendor check: a Cyclone DDS client built by idlc from idl/goniobias.idl publishes
// AngleSamples (3 planar channels, known S_beta) and reads BiasEstimates from goniobias serve.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "dds/dds.h"
#include "goniobias.h"

int main(int argc, char** argv) {
  int domain = atoi(argv[1]);
  dds_entity_t p = dds_create_participant(domain, NULL, NULL);
  if (p < 0) { printf("participant failed\n"); return 1; }
  dds_entity_t ts = dds_create_topic(p, &goniobias_AngleSample_desc, "AngleSamples", NULL, NULL);
  dds_entity_t te = dds_create_topic(p, &goniobias_BiasEstimate_desc, "BiasEstimates", NULL, NULL);
  dds_qos_t* wq = dds_create_qos();
  dds_qset_reliability(wq, DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_entity_t w = dds_create_writer(p, ts, wq, NULL);
  dds_qos_t* rq = dds_create_qos();
  dds_qset_reliability(rq, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_durability(rq, DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_qset_history(rq, DDS_HISTORY_KEEP_LAST, 1);
  // goniobias publishes estimates with EXCLUSIVE ownership (hot standby): a SHARED reader does
  // not match an EXCLUSIVE writer.
  dds_qset_ownership(rq, DDS_OWNERSHIP_EXCLUSIVE);
  dds_entity_t r = dds_create_reader(p, te, rq, NULL);
  // wait for the service's reader
  dds_set_status_mask(w, DDS_PUBLICATION_MATCHED_STATUS);
  for (int i = 0; i < 200; ++i) {
    dds_publication_matched_status_t st;
    dds_get_publication_matched_status(w, &st);
    if (st.current_count > 0) break;
    dds_sleepfor(DDS_MSECS(50));
  }
  dds_sleepfor(DDS_MSECS(300));
  const double deg = M_PI / 180.0, sbeta[3] = {0.2 * deg, -0.1 * deg, 0.05 * deg};
  const double incl[3] = {40 * deg, 55 * deg, 30 * deg}, node[3] = {0.3, -1.0, 2.0};
  struct timespec now; clock_gettime(CLOCK_REALTIME, &now);
  int64_t t0 = (int64_t)now.tv_sec * 1000000000LL + now.tv_nsec;
  for (int i = 0; i < 120; ++i) {
    for (int k = 0; k < 3; ++k) {
      goniobias_AngleSample s;
      memset(&s, 0, sizeof s);
      snprintf(s.channel_id, sizeof s.channel_id, "cyclone/%d", k);
      s.seq = (uint64_t)i + 1;
      s.t_ns = t0 + (int64_t)i * 50000000LL;
      double a = -node[k] - 0.6 + 0.012 * i;
      s.alpha_rad = a;
      s.beta_rad = atan(tan(incl[k]) * sin(a + node[k])) + sbeta[k];
      s.sigma_beta_rad = s.sigma_alpha_rad = 0;  // the service's default sigma
      dds_write(w, &s);
    }
    dds_sleepfor(DDS_MSECS(5));
  }
  int got = 0;
  for (int tries = 0; tries < 100 && got < 3; ++tries) {
    void* samples[8] = {0};
    dds_sample_info_t infos[8];
    int n = dds_take(r, samples, infos, 8, 8);
    for (int i = 0; i < n; ++i) {
      if (!infos[i].valid_data) continue;
      goniobias_BiasEstimate* e = samples[i];
      printf("%s status=%d s_beta_deg=%.6f sigma_deg=%.2e n=%u method=%d\n", e->channel_id,
             (int)e->status, e->s_beta_rad / deg, e->sigma_s_beta_rad / deg, e->n_samples,
             (int)e->method);
      if (strncmp(e->channel_id, "cyclone/", 8) == 0 && e->n_samples == 120) {
        // Noise-free planar tracks: the estimate must be the truth (to far below a microradian)
        // with status ok, or the wire types disagree between the two vendors somewhere.
        const int k = atoi(e->channel_id + 8);
        const double err = k >= 0 && k < 3 ? fabs(e->s_beta_rad - sbeta[k]) : INFINITY;
        if (e->status == goniobias_ESTIMATE_OK && err < 1e-6) {
          ++got;
        } else {
          printf("%s: wrong estimate (error %.3e rad, status %d)\n", e->channel_id, err,
                 (int)e->status);
        }
      }
    }
    if (n > 0) dds_return_loan(r, samples, n);
    dds_sleepfor(DDS_MSECS(100));
  }
  printf("final estimates from 120 samples, ok and equal to the truth: %d of 3\n", got);
  dds_delete(p);
  return got == 3 ? 0 : 2;
}

// Cross-vendor check of idl/goniobias.idl: a Cyclone DDS client built by idlc, with Cyclone's
// default QoS except where a consumer must ask for more (RELIABLE + TRANSIENT_LOCAL on the
// estimates, docs/service.md). Ownership is never set: the default (SHARED) must work against a
// default goniobias deployment. Three roles, one per direction (run.sh drives them):
//   service DOMAIN           publishes AngleSamples of 3 noise-free planar channels with known
//                            S_beta to `goniobias serve` and reads its BiasEstimates back: every
//                            channel's final estimate must be ok and equal to the truth.
//   read-samples DOMAIN N CSV  reads the AngleSamples and AngleSampleBatches goniobias publishes
//                            (`replay`) until N samples arrived or none for 3 s; checks that all
//                            N came and seq increases strictly per channel; writes them as CSV
//                            (every double exactly) for `goniobias estimate`.
//   write-estimates DOMAIN   publishes 3 BiasEstimates with known values (RELIABLE,
//                            TRANSIENT_LOCAL) and keeps them for 30 s for `goniobias monitor`.
// Exit 0 on success, 2 on a failed check, 1 on a DDS error.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "dds/dds.h"
#include "goniobias.h"

static const double kDeg = M_PI / 180.0;

static int64_t WallNs(void) {
  struct timespec now;
  clock_gettime(CLOCK_REALTIME, &now);
  return (int64_t)now.tv_sec * 1000000000LL + now.tv_nsec;
}

// The consumer QoS of docs/service.md: Cyclone's defaults plus RELIABLE and TRANSIENT_LOCAL.
static dds_qos_t* EstimateQos(void) {
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_durability(q, DDS_DURABILITY_TRANSIENT_LOCAL);
  return q;
}

static int WaitPublicationMatched(dds_entity_t w, int max_ms) {
  for (int waited = 0; waited < max_ms; waited += 50) {
    dds_publication_matched_status_t st;
    dds_get_publication_matched_status(w, &st);
    if (st.current_count > 0) return 1;
    dds_sleepfor(DDS_MSECS(50));
  }
  return 0;
}

static int RunService(dds_entity_t p) {
  dds_entity_t ts = dds_create_topic(p, &goniobias_AngleSample_desc, "AngleSamples", NULL, NULL);
  dds_entity_t te = dds_create_topic(p, &goniobias_BiasEstimate_desc, "BiasEstimates", NULL, NULL);
  dds_entity_t w = dds_create_writer(p, ts, NULL, NULL);  // default: BEST_EFFORT, as documented
  dds_qos_t* rq = EstimateQos();
  dds_entity_t r = dds_create_reader(p, te, rq, NULL);
  dds_delete_qos(rq);
  if (ts < 0 || te < 0 || w < 0 || r < 0) {
    printf("service: cannot create topics, writer or reader\n");
    return 1;
  }
  if (!WaitPublicationMatched(w, 10000)) printf("service: no sample reader matched in 10 s\n");
  dds_sleepfor(DDS_MSECS(300));  // the service's reader matches our writer a little later
  const double sbeta[3] = {0.2 * kDeg, -0.1 * kDeg, 0.05 * kDeg};
  const double incl[3] = {40 * kDeg, 55 * kDeg, 30 * kDeg}, node[3] = {0.3, -1.0, 2.0};
  const int n_samples = 120;
  const int64_t t0 = WallNs();
  for (int i = 0; i < n_samples; ++i) {
    for (int k = 0; k < 3; ++k) {
      goniobias_AngleSample s;
      memset(&s, 0, sizeof s);
      snprintf(s.channel_id, sizeof s.channel_id, "cyclone/%d", k);
      s.seq = (uint64_t)i + 1;
      s.t_ns = t0 + (int64_t)i * 50000000LL;
      const double a = -node[k] - 0.6 + 0.012 * i;
      s.alpha_rad = a;
      s.beta_rad = atan(tan(incl[k]) * sin(a + node[k])) + sbeta[k];
      s.sigma_beta_rad = s.sigma_alpha_rad = 0;  // the service's default sigma
      dds_write(w, &s);
    }
    dds_sleepfor(DDS_MSECS(5));
  }
  int ok[3] = {0, 0, 0};
  for (int tries = 0; tries < 150 && !(ok[0] && ok[1] && ok[2]); ++tries) {
    void* samples[8] = {0};
    dds_sample_info_t infos[8];
    const int n = dds_take(r, samples, infos, 8, 8);
    for (int i = 0; i < n; ++i) {
      if (!infos[i].valid_data) continue;
      const goniobias_BiasEstimate* e = samples[i];
      printf("%s status=%d s_beta_deg=%.6f sigma_deg=%.2e n=%u method=%d\n", e->channel_id,
             (int)e->status, e->s_beta_rad / kDeg, e->sigma_s_beta_rad / kDeg, e->n_samples,
             (int)e->method);
      if (strncmp(e->channel_id, "cyclone/", 8) != 0 || e->n_samples != (uint32_t)n_samples) {
        continue;
      }
      // Noise-free planar tracks: the estimate must be the truth (to far below a microradian)
      // with status ok, or the wire types disagree between the two vendors somewhere.
      const int k = atoi(e->channel_id + 8);
      const double err = k >= 0 && k < 3 ? fabs(e->s_beta_rad - sbeta[k]) : INFINITY;
      if (e->status == goniobias_ESTIMATE_OK && err < 1e-6) {
        ok[k] = 1;
      } else {
        printf("%s: wrong estimate (error %.3e rad, status %d)\n", e->channel_id, err,
               (int)e->status);
      }
    }
    if (n > 0) dds_return_loan(r, samples, n);
    dds_sleepfor(DDS_MSECS(100));
  }
  const int got = ok[0] + ok[1] + ok[2];
  printf("service: channels whose final estimate (%d samples) is ok and the truth: %d of 3\n",
         n_samples, got);
  return got == 3 ? 0 : 2;
}

#define kMaxChannels 16

// What read-samples has seen, per channel: the last seq, to check it increases.
typedef struct {
  char ids[kMaxChannels][sizeof(((goniobias_AngleSample*)0)->channel_id)];
  uint64_t last_seq[kMaxChannels];
  int n_ids, seq_errors;
  long received;
  FILE* csv;
} SampleLog;

static void LogSample(SampleLog* log, const char* channel_id, uint64_t seq, int64_t t_ns,
                      double beta_rad, double alpha_rad, double sigma_beta_rad,
                      double sigma_alpha_rad) {
  int k = 0;
  while (k < log->n_ids && strcmp(log->ids[k], channel_id) != 0) ++k;
  if (k == log->n_ids && log->n_ids < kMaxChannels) {
    snprintf(log->ids[log->n_ids++], sizeof log->ids[0], "%s", channel_id);
  }
  if (k < log->n_ids) {
    if (seq <= log->last_seq[k]) ++log->seq_errors;
    log->last_seq[k] = seq;
  }
  // %.17g: every double exactly as received, so `goniobias estimate` sees the same numbers.
  fprintf(log->csv, "%s,%.9f,%.17g,%.17g,%.17g,%.17g\n", channel_id, (double)t_ns * 1e-9, beta_rad,
          alpha_rad, sigma_beta_rad, sigma_alpha_rad);
  ++log->received;
}

static int RunReadSamples(dds_entity_t p, long expected, const char* csv_path) {
  dds_entity_t ts = dds_create_topic(p, &goniobias_AngleSample_desc, "AngleSamples", NULL, NULL);
  dds_entity_t tb =
      dds_create_topic(p, &goniobias_AngleSampleBatch_desc, "AngleSampleBatches", NULL, NULL);
  // Defaults (BEST_EFFORT, VOLATILE), deep enough for a burst of batches per channel.
  dds_qos_t* q = dds_create_qos();
  dds_qset_history(q, DDS_HISTORY_KEEP_ALL, 0);
  dds_entity_t rs = dds_create_reader(p, ts, q, NULL);
  dds_entity_t rb = dds_create_reader(p, tb, q, NULL);
  dds_delete_qos(q);
  SampleLog log;
  memset(&log, 0, sizeof log);
  log.csv = fopen(csv_path, "w");
  if (ts < 0 || tb < 0 || rs < 0 || rb < 0 || log.csv == NULL) {
    printf("read-samples: cannot create the readers or open %s\n", csv_path);
    return 1;
  }
  fprintf(log.csv, "channel_id,t_s,beta_rad,alpha_rad,sigma_beta_rad,sigma_alpha_rad\n");
  int idle_ms = 0;
  // 30 s to see the first sample (the publisher waits for us to match), then stop after 3 s
  // without one.
  while (log.received < expected && idle_ms < (log.received == 0 ? 30000 : 3000)) {
    void* samples[64] = {0};
    dds_sample_info_t infos[64];
    int got = 0;
    int n = dds_take(rs, samples, infos, 64, 64);
    for (int i = 0; i < n; ++i) {
      if (!infos[i].valid_data) continue;
      const goniobias_AngleSample* s = samples[i];
      LogSample(&log, s->channel_id, s->seq, s->t_ns, s->beta_rad, s->alpha_rad, s->sigma_beta_rad,
                s->sigma_alpha_rad);
    }
    if (n > 0) {
      dds_return_loan(rs, samples, n);
      got += n;
    }
    n = dds_take(rb, samples, infos, 64, 64);
    for (int i = 0; i < n; ++i) {
      if (!infos[i].valid_data) continue;
      const goniobias_AngleSampleBatch* b = samples[i];
      for (uint32_t j = 0; j < b->samples._length; ++j) {
        const goniobias_AngleSampleItem* s = &b->samples._buffer[j];
        LogSample(&log, b->channel_id, s->seq, s->t_ns, s->beta_rad, s->alpha_rad,
                  s->sigma_beta_rad, s->sigma_alpha_rad);
      }
    }
    if (n > 0) {
      dds_return_loan(rb, samples, n);
      got += n;
    }
    if (got > 0) {
      idle_ms = 0;
    } else {
      dds_sleepfor(DDS_MSECS(20));
      idle_ms += 20;
    }
  }
  fclose(log.csv);
  printf("read-samples: %ld of %ld samples, %d channels, %d seq not increasing\n", log.received,
         expected, log.n_ids, log.seq_errors);
  return log.received == expected && log.seq_errors == 0 ? 0 : 2;
}

static int RunWriteEstimates(dds_entity_t p) {
  dds_entity_t te = dds_create_topic(p, &goniobias_BiasEstimate_desc, "BiasEstimates", NULL, NULL);
  dds_qos_t* wq = EstimateQos();
  dds_entity_t w = dds_create_writer(p, te, wq, NULL);
  dds_delete_qos(wq);
  if (te < 0 || w < 0) {
    printf("write-estimates: cannot create the writer\n");
    return 1;
  }
  const int64_t t0 = WallNs();
  for (int k = 0; k < 3; ++k) {
    goniobias_BiasEstimate e;
    memset(&e, 0, sizeof e);
    snprintf(e.channel_id, sizeof e.channel_id, "cyclone-est/%d", k);
    // Values run.sh checks on the goniobias side: s_beta = (k+1) * 10 arcsec, sigma = (k+1)
    // arcsec, n = 100 + k, estimate_seq = 7 + k.
    e.t_ns = t0 + k;
    e.t_first_ns = t0 - 1000000000LL;
    e.s_beta_rad = (k + 1) * 10.0 / 206264.80624709636;
    e.sigma_s_beta_rad = (k + 1) * 1.0 / 206264.80624709636;
    e.status = goniobias_ESTIMATE_OK;
    e.method = goniobias_METHOD_ML_FIT;
    e.n_samples = e.n_samples_window = 100 + (uint32_t)k;
    e.dof = e.n_samples - 3;
    e.estimate_seq = 7 + (uint64_t)k;
    e.published_t_ns = t0;
    dds_write(w, &e);
  }
  printf("write-estimates: 3 estimates written, kept for late readers for 30 s\n");
  fflush(stdout);
  dds_sleepfor(DDS_SECS(30));  // run.sh stops us once the reader got them
  return 0;
}

int main(int argc, char** argv) {
  if (argc < 3) {
    fprintf(stderr,
            "usage: %s service DOMAIN | read-samples DOMAIN N CSV | write-estimates DOMAIN\n",
            argv[0]);
    return 1;
  }
  const char* role = argv[1];
  dds_entity_t p = dds_create_participant(atoi(argv[2]), NULL, NULL);
  if (p < 0) {
    printf("participant failed\n");
    return 1;
  }
  int rc = 1;
  if (strcmp(role, "service") == 0) {
    rc = RunService(p);
  } else if (strcmp(role, "read-samples") == 0 && argc == 5) {
    rc = RunReadSamples(p, atol(argv[3]), argv[4]);
  } else if (strcmp(role, "write-estimates") == 0) {
    rc = RunWriteEstimates(p);
  } else {
    fprintf(stderr, "unknown role or arguments: %s\n", role);
  }
  dds_delete(p);
  return rc;
}

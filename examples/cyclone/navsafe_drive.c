/* navsafe-cyclone-drive: drives one env of a real-time navsafe-server over
 * navsafe's own topics (docs/protocol.md) from Eclipse Cyclone DDS (C API),
 * with types that Cyclone's idlc generates from idl/navsafe/msg/protocol.idl:
 * it finds a live real-time server on navsafe/server_status (partition P),
 * joins its data partition, answers the newest navsafe/observation of the
 * env with a constant navsafe/action, and says whether the server applied it
 * (StepHeader.applied_* equal to the command, action_source LATEST).
 *
 *   navsafe-cyclone-drive [--domain N] [--partition P] [--env 0] [--v 0.3]
 *       [--w 0.2] [--seconds 4]
 *
 * Cyclone settings (CYCLONEDDS_URI; docs/protocol.md, "Another DDS vendor"):
 * the types are @final (XCDR1), and Internal/GenerateKeyhash=true makes the
 * server notice at once when this client leaves. Exit codes: 0 applied,
 * 1 not applied, 2 no server or no observation, 3 DDS error, 4 bad command
 * line.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "dds/dds.h"
#include "protocol.h"

#define MAX_TAKE 16

typedef struct {
  int domain;
  const char* partition;
  int env;
  double v, w, seconds;
} Args;

static int ParseArgs(int argc, char** argv, Args* a) {
  a->domain = 0;
  a->partition = "navsafe";
  a->env = 0;
  a->v = 0.3;
  a->w = 0.2;
  a->seconds = 4.0;
  for (int i = 1; i < argc; i += 2) {
    if (i + 1 >= argc) return -1;
    const char* k = argv[i];
    const char* v = argv[i + 1];
    if (strcmp(k, "--partition") == 0) {
      a->partition = v;
      continue;
    }
    char* end = NULL;
    const double x = strtod(v, &end);
    if (end == v || *end != '\0' || !isfinite(x)) return -1;
    if (strcmp(k, "--domain") == 0 && x >= 0 && x <= 232 && x == floor(x)) {
      a->domain = (int)x;
    } else if (strcmp(k, "--env") == 0 && x >= 0 && x < 64 && x == floor(x)) {
      a->env = (int)x;
    } else if (strcmp(k, "--v") == 0) {
      a->v = x;
    } else if (strcmp(k, "--w") == 0) {
      a->w = x;
    } else if (strcmp(k, "--seconds") == 0 && x > 0 && x <= 3600) {
      a->seconds = x;
    } else {
      return -1;
    }
  }
  return 0;
}

static double Now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* A subscriber or publisher in one partition. */
static dds_qos_t* PartitionQos(const char* partition) {
  dds_qos_t* q = dds_create_qos();
  dds_qset_partition1(q, partition);
  return q;
}

/* The endpoint QoS of docs/protocol.md §2 for `durability`, keep last `depth`. */
static dds_qos_t* EndpointQos(dds_durability_kind_t durability, int depth) {
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  dds_qset_durability(q, durability);
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, depth);
  return q;
}

int main(int argc, char** argv) {
  Args a;
  if (ParseArgs(argc, argv, &a) != 0) {
    fprintf(stderr,
            "usage: %s [--domain N] [--partition P] [--env K] [--v MPS] [--w RADPS] "
            "[--seconds S]\n",
            argv[0]);
    return 4;
  }
  const dds_entity_t p = dds_create_participant((dds_domainid_t)a.domain, NULL, NULL);
  if (p < 0) {
    fprintf(stderr, "dds_create_participant: %s\n", dds_strretcode(p));
    return 3;
  }
  int rc = 3;

  /* 1. A live real-time server, from its status heartbeat (partition P). */
  dds_qos_t* q = PartitionQos(a.partition);
  const dds_entity_t status_sub = dds_create_subscriber(p, q, NULL);
  dds_delete_qos(q);
  const dds_entity_t status_t =
      dds_create_topic(p, &navsafe_msg_ServerStatus_desc, "navsafe/server_status", NULL, NULL);
  q = EndpointQos(DDS_DURABILITY_TRANSIENT_LOCAL, 1);
  const dds_entity_t status_r = dds_create_reader(status_sub, status_t, q, NULL);
  dds_delete_qos(q);
  if (status_r < 0) {
    fprintf(stderr, "status reader: %s\n", dds_strretcode(status_r));
    goto done;
  }
  navsafe_msg_ServerStatus* status = navsafe_msg_ServerStatus__alloc();
  void* status_buf[1] = {status};
  dds_sample_info_t info;
  int found = 0;
  for (const double end = Now() + 15.0; !found && Now() < end; dds_sleepfor(DDS_MSECS(50))) {
    while (dds_take(status_r, status_buf, &info, 1, 1) > 0) {
      if (info.valid_data && status->state == navsafe_msg_SERVER_RUNNING &&
          status->mode == navsafe_msg_MODE_REALTIME && (uint32_t)a.env < status->num_envs) {
        found = 1;
        break;
      }
    }
  }
  if (!found) {
    fprintf(stderr, "no real-time navsafe server with env %d in domain %d, partition '%s'\n", a.env,
            a.domain, a.partition);
    rc = 2;
    navsafe_msg_ServerStatus_free(status, DDS_FREE_ALL);
    goto done;
  }
  char server_id[48], data_partition[128];
  snprintf(server_id, sizeof server_id, "%s", status->server_id);
  snprintf(data_partition, sizeof data_partition, "%s", status->data_partition);
  navsafe_msg_ServerStatus_free(status, DDS_FREE_ALL);
  dds_delete(status_sub);

  /* 2. Observations in, actions out, in the server's data partition. */
  q = PartitionQos(data_partition);
  const dds_entity_t sub = dds_create_subscriber(p, q, NULL);
  const dds_entity_t pub = dds_create_publisher(p, q, NULL);
  dds_delete_qos(q);
  const dds_entity_t obs_t =
      dds_create_topic(p, &navsafe_msg_Observation_desc, "navsafe/observation", NULL, NULL);
  const dds_entity_t act_t =
      dds_create_topic(p, &navsafe_msg_Action_desc, "navsafe/action", NULL, NULL);
  q = EndpointQos(DDS_DURABILITY_VOLATILE, 8);
  const dds_entity_t obs_r = dds_create_reader(sub, obs_t, q, NULL);
  const dds_entity_t act_w = dds_create_writer(pub, act_t, q, NULL);
  dds_delete_qos(q);
  if (obs_r < 0 || act_w < 0) {
    fprintf(stderr, "data endpoints: %s\n", dds_strretcode(obs_r < 0 ? obs_r : act_w));
    goto done;
  }

  /* 3. Answer the env's newest observation; count those that applied it. */
  long n_obs = 0, n_applied = 0, n_sent = 0;
  uint64_t last_episode = 0;
  uint32_t last_step = 0;
  int have = 0;
  void* samples[MAX_TAKE];
  dds_sample_info_t infos[MAX_TAKE];
  for (const double end = Now() + a.seconds; Now() < end; dds_sleepfor(DDS_MSECS(5))) {
    memset(samples, 0, sizeof samples);
    const dds_return_t n = dds_take(obs_r, samples, infos, MAX_TAKE, MAX_TAKE);
    if (n < 0) break;
    int fresh = 0;
    for (int i = 0; i < n; ++i) {
      const navsafe_msg_Observation* o = samples[i];
      if (!infos[i].valid_data || (int)o->env_id != a.env || strcmp(o->server_id, server_id) != 0) {
        continue;
      }
      ++n_obs;
      const navsafe_msg_StepHeader* h = &o->header;
      if (h->action_source == navsafe_msg_ACTION_LATEST && fabs(h->applied_v_mps - a.v) < 1e-9 &&
          fabs(h->applied_w_radps - a.w) < 1e-9) {
        ++n_applied;
      }
      if (!h->done) {
        last_episode = h->episode_id;
        last_step = h->step;
        have = fresh = 1;
      }
    }
    if (n > 0) dds_return_loan(obs_r, samples, n);
    if (have && fresh) {
      navsafe_msg_Action act;
      memset(&act, 0, sizeof act);
      snprintf(act.server_id, sizeof act.server_id, "%s", server_id);
      act.env_id = (uint32_t)a.env;
      act.episode_id = last_episode;
      act.step = last_step;
      act.v_mps = a.v;
      act.w_radps = a.w;
      if (dds_write(act_w, &act) == DDS_RETCODE_OK) ++n_sent;
    }
  }
  printf(
      "server '%s' env %d: %ld observations, %ld actions sent, %ld steps applied (%.3f, %.3f): "
      "%s\n",
      server_id, a.env, n_obs, n_sent, n_applied, a.v, a.w,
      n_applied > 0 ? "APPLIED" : (n_obs > 0 ? "NOT APPLIED" : "NO OBSERVATION"));
  rc = n_applied > 0 ? 0 : (n_obs > 0 ? 1 : 2);
done:
  dds_delete(p);
  return rc;
}

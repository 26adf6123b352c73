/* atdrive sweep over MPI ranks (built when CMake finds MPI: ATD_HAVE_MPI).
 *
 * Rank 0 hands the runs out and writes the table; every rank runs. Runs differ in cost (a
 * variant that shifts more, a failing one that stops early), so the runs are dealt one at a
 * time as the ranks ask for them: each worker holds two (the next is there when it finishes
 * one), and rank 0 runs its own, answering the others between the rows of its runs. A worker sends back the text
 * of its run's row, formatted by the code that formats a serial run's row, and rank 0 writes
 * the rows in run order (sweep_job_put): the table is the serial table, byte for byte.
 *
 * Faults. A failed run is a row like any other. A signal (mpirun forwards SIGINT and SIGTERM
 * to every rank) stops the runs in progress; rank 0 keeps the rows written so far for
 * --resume. A rank that dies: Open MPI ends the whole job and says which rank; should rank 0
 * be left waiting, it names the ranks that did not send back their runs. */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "atdrive/status.h"
#include "cli_output.h"
#include "sweep.h"

#ifdef ATD_HAVE_MPI
#include <mpi.h>

enum { TAG_WORK = 1, TAG_STOP = 2, TAG_RESULT = 3 };
/* Runs a worker holds at once. */
#define IN_HAND 2
/* How long rank 0 waits for the runs in hand once stopped [s]. */
#define STOP_WAIT_S 5.0

int sweep_mpi_built(void)
{
    return 1;
}

/* Whether the process was started by an MPI launcher (Open MPI, MPICH/PMI, PMIx). */
static int launched(void)
{
    return getenv("OMPI_COMM_WORLD_SIZE") != NULL || getenv("PMI_SIZE") != NULL ||
           getenv("PMIX_RANK") != NULL;
}

int sweep_mpi_init(int *argc, char ***argv, int *rank)
{
    *rank = 0;
    if (!launched()) {
        return 1;
    }
    int provided = 0, size = 1;
    if (MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS) {
        return 1;
    }
    MPI_Comm_rank(MPI_COMM_WORLD, rank);
    MPI_Comm_size(MPI_COMM_WORLD, &size);
    return size;
}

void sweep_mpi_finish(int failed)
{
    (void)failed;
    int on = 0, off = 0;
    MPI_Initialized(&on);
    MPI_Finalized(&off);
    if (on && !off) {
        MPI_Finalize();
    }
}

static void pause_briefly(void)
{
    struct timespec ts = {0, 100000}; /* 0.1 ms */
    nanosleep(&ts, NULL);
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* A result: "k\t" and the row (empty when the run was stopped). */
static int receive_result(sweep_job *job, char *buf, size_t len, int *from, long *k)
{
    MPI_Status st;
    MPI_Recv(buf, (int)len - 1, MPI_CHAR, MPI_ANY_SOURCE, TAG_RESULT, MPI_COMM_WORLD, &st);
    int n = 0;
    MPI_Get_count(&st, MPI_CHAR, &n);
    buf[n > 0 ? n : 0] = '\0';
    *from = st.MPI_SOURCE;
    char *tab = strchr(buf, '\t');
    *k = strtol(buf, NULL, 10);
    if (tab != NULL && tab[1] != '\0') {
        sweep_job_put(job, (size_t)*k, tab + 1);
        return 1;
    }
    return 0;
}

static void send_work(int w, long k)
{
    MPI_Send(&k, 1, MPI_LONG, w, TAG_WORK, MPI_COMM_WORLD);
}

static void send_stop(int w)
{
    long none = -1;
    MPI_Send(&none, 1, MPI_LONG, w, TAG_STOP, MPI_COMM_WORLD);
}

/* Rank 0's account of the runs dealt out. */
typedef struct coord {
    sweep_job *job;
    int size;
    size_t next, n;
    int *held;   /* [rank]: runs in hand */
    long *last;  /* [rank]: the last run sent */
    int outstanding;
    char *buf;   /* a result */
} coord;

/* Deals run `next` to rank w, or stops w when nothing is left and it holds none. */
static void deal(coord *c, int w)
{
    if (c->next < c->n && !sweep_job_stopped()) {
        c->last[w] = (long)c->next;
        send_work(w, (long)c->next++);
        c->held[w]++;
        c->outstanding++;
    } else if (c->held[w] == 0) {
        send_stop(w);
    }
}

/* Takes every result that has arrived and answers each sender with its next run. */
static void serve(void *user)
{
    coord *c = user;
    while (1) {
        int flag = 0;
        MPI_Status st;
        MPI_Iprobe(MPI_ANY_SOURCE, TAG_RESULT, MPI_COMM_WORLD, &flag, &st);
        if (!flag) {
            return;
        }
        int w = 0;
        long k = 0;
        receive_result(c->job, c->buf, SWEEP_ROW_LEN + 32, &w, &k);
        c->held[w]--;
        c->outstanding--;
        deal(c, w);
    }
}

static int coordinator(sweep_job *job, int size)
{
    coord c = {job, size, sweep_job_first(job), sweep_job_count(job), NULL, NULL, 0, NULL};
    c.held = calloc((size_t)size, sizeof *c.held);
    c.last = calloc((size_t)size, sizeof *c.last);
    c.buf = malloc(SWEEP_ROW_LEN + 32);
    char *row = malloc(SWEEP_ROW_LEN);
    int rc = ATD_OK;
    if (c.held == NULL || c.last == NULL || c.buf == NULL || row == NULL) {
        c.next = c.n; /* nothing to deal: every rank is stopped */
        rc = ATD_ERR_NOMEM;
    }
    for (int w = 1; w < size; w++) {
        for (int d = 0; d < IN_HAND && c.next < c.n && !sweep_job_stopped(); d++) {
            deal(&c, w);
        }
        if (c.held == NULL || c.held[w] == 0) {
            send_stop(w);
        }
    }
    /* During its own runs rank 0 answers between their rows. */
    sweep_job_serve(job, serve, &c);
    double stopped_at = 0.0;
    while (rc == ATD_OK) {
        serve(&c);
        if (c.next < c.n && !sweep_job_stopped()) {
            size_t k = c.next++;
            if (sweep_job_run(job, k, row, SWEEP_ROW_LEN) == ATD_OK) {
                sweep_job_put(job, k, row);
            }
            continue;
        }
        if (c.outstanding == 0) {
            break;
        }
        if (sweep_job_stopped()) {
            if (stopped_at == 0.0) {
                stopped_at = now_s();
            } else if (now_s() - stopped_at > STOP_WAIT_S) {
                for (int w = 1; w < size; w++) {
                    if (c.held[w] > 0) {
                        atd_cli_line(stderr, "atdrive sweep: MPI rank %d did not send back its "
                                     "%d run%s (the last run %ld) within %.0f s of the stop: it "
                                     "may have died", w, c.held[w], c.held[w] == 1 ? "" : "s",
                                     c.last[w], STOP_WAIT_S);
                    }
                }
                rc = ATD_ERR_INTERRUPTED;
                break;
            }
        }
        pause_briefly();
    }
    sweep_job_serve(job, NULL, NULL);
    free(c.held);
    free(c.last);
    free(c.buf);
    free(row);
    return rc;
}

static int worker(sweep_job *job)
{
    char *buf = malloc(SWEEP_ROW_LEN + 32);
    if (buf == NULL) {
        return ATD_ERR_NOMEM;
    }
    while (1) {
        long k = -1;
        MPI_Status st;
        MPI_Recv(&k, 1, MPI_LONG, 0, MPI_ANY_TAG, MPI_COMM_WORLD, &st);
        if (st.MPI_TAG == TAG_STOP || k < 0) {
            break;
        }
        int w = snprintf(buf, 32, "%ld\t", k);
        if (sweep_job_run(job, (size_t)k, buf + w, SWEEP_ROW_LEN) != ATD_OK) {
            buf[w] = '\0';
        }
        MPI_Send(buf, (int)strlen(buf), MPI_CHAR, 0, TAG_RESULT, MPI_COMM_WORLD);
    }
    free(buf);
    return ATD_OK;
}

int sweep_mpi_run(sweep_job *job, int rank, int size)
{
    /* Every rank set up (its spec, base scenario, and on rank 0 the table), or none runs. */
    int ok = rank >= 0, all = 0;
    MPI_Allreduce(&ok, &all, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
    if (!all) {
        if (rank == 0) {
            atd_cli_line(stderr, "atdrive sweep: a rank could not set the sweep up (its message "
                         "above); nothing was run");
        }
        return ATD_ERR_INVALID;
    }
    return rank == 0 ? coordinator(job, size) : worker(job);
}

#else

int sweep_mpi_built(void)
{
    return 0;
}

int sweep_mpi_init(int *argc, char ***argv, int *rank)
{
    (void)argc;
    (void)argv;
    *rank = 0;
    return 1;
}

void sweep_mpi_finish(int failed)
{
    (void)failed;
}

int sweep_mpi_run(sweep_job *job, int rank, int size)
{
    (void)job;
    (void)rank;
    (void)size;
    return ATD_ERR_INVALID;
}

#endif

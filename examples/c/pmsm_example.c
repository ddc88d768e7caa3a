/* pmsm-ffi from C: the paper's adaptive two-phase controller (eq. 42) for two samples,
 * checked against numbers computed by hand; a bad gain named by the init status; a NaN
 * measurement giving 0 A and the fault bit while the loop goes on; NULL pointers.
 *
 * Host:       gcc -std=c99 -I../../crates/ffi/include pmsm_example.c libpmsm_ffi.a -lm ...
 * Cortex-M4F: arm-none-eabi-gcc -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16
 *             --specs=nosys.specs ... (against the thumbv7em-none-eabihf libpmsm_ffi.a)
 * .ci/ffi-pil.sh does both; crates/ffi/tests/c_example.rs builds and runs it on the host.
 * Prints one line per check and "N passed, M failed"; exit status 0 only if all passed. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "pmsm.h"

static int passed, failed;

static void check(int ok, const char *what) {
  printf("%s: %s\n", ok ? "ok  " : "FAIL", what);
  if (ok) passed++; else failed++;
}

static int near(float x, float want, float tol) { return fabsf(x - want) <= tol; }

int main(void) {
  PmsmSmc smc; /* caller storage: no allocation in the library */
  PmsmSmcConfig cfg = pmsm_smc_config_paper_adaptive();
  PmsmInitResult r = pmsm_smc_init(&smc, &cfg, 1e-4f);
  check(r.status == PMSM_STATUS_OK, "paper adaptive controller initialised");

  /* θ_d = 1 rad, θ = 0, ω = 2 rad/s. By hand (Table 1: Ĵ = 1.32e-3, B̂ = 0.093e-3,
   * K̂t = 0.6732; C = 100, K₃ = 5, γ = 2000, Ê(0) = 0):
   *   s    = C e + ė = 100·1 + (0 − 2) = 98 rad/s                        (eq. 38)
   *   u_eq = (Ĵ/K̂t)·C·(0 − 2) + (B̂/K̂t)·2 = −0.3921569 + 0.0002763 A    (eq. 39)
   *        = −0.3918806 A
   *   u    = u_eq + Ê sgn(s) + K₃ s = −0.3918806 + 0 + 490 = 489.6081 A  (eq. 42)
   *   Ê(1) = ts·(K̂t/Ĵ)/γ·|s| = 1e-4·510/2000·98 = 2.499e-3 A            (eq. 35)  */
  PmsmReference ref = {1.0f, 0.0f, 0.0f};
  PmsmMeasurement m = {0.0f, 2.0f, 0, 0.0f, 0.0f};
  PmsmOutput out;
  PmsmStatus st = pmsm_smc_update(&smc, &ref, &m, &out);
  check(st == PMSM_STATUS_OK && out.fault == 0, "first sample healthy");
  check(out.s == 98.0f, "s = 98 rad/s");
  check(near(out.u_eq, -0.3918806f, 1e-6f), "u_eq = -0.3918806 A");
  check(out.e_hat == 0.0f && out.u_sw == 0.0f, "E_hat(0) = 0, no switching term yet");
  check(out.u_ks == 490.0f, "K3 s = 490 A");
  check(near(out.iq_ref, 489.6081f, 1e-3f), "i_q* = 489.6081 A");
  pmsm_smc_update(&smc, &ref, &m, &out);
  check(near(out.e_hat, 2.499e-3f, 1e-7f), "E_hat(1) = 2.499e-3 A (eq. 35)");
  check(near(out.iq_ref, 489.6081f + 2.499e-3f, 1e-3f), "second command adds E_hat sgn(s)");

  /* A NaN measurement: 0 A and the fault bit; the state is untouched and the loop goes on. */
  PmsmMeasurement bad = {NAN, 2.0f, 0, 0.0f, 0.0f};
  pmsm_smc_update(&smc, &ref, &bad, &out);
  check(out.iq_ref == 0.0f && (out.fault & PMSM_FAULT_NON_FINITE_INPUT), "NaN -> 0 A + fault bit");
  PmsmMeasurement far = {1e30f, 0.0f, 0, 0.0f, 0.0f};
  pmsm_smc_update(&smc, &ref, &far, &out);
  check(out.iq_ref == 0.0f && (out.fault & PMSM_FAULT_ABSURD_INPUT), "1e30 rad -> 0 A + fault bit");
  pmsm_smc_update(&smc, &ref, &m, &out);
  check(out.fault == 0 && near(out.e_hat, 2 * 2.499e-3f, 1e-7f), "loop goes on, E_hat kept");

  /* A bad gain: the status names the field. */
  PmsmSmcConfig neg = pmsm_smc_config_paper_adaptive();
  neg.switching.gamma = -1.0f;
  PmsmSmc smc2;
  r = pmsm_smc_init(&smc2, &neg, 1e-4f);
  printf("      init with gamma = -1: status %d, field \"%s\", value %g\n", (int)r.status,
         pmsm_field_name(r.field), r.value);
  check(r.status == PMSM_STATUS_NOT_POSITIVE && strcmp(pmsm_field_name(r.field), "switching.gamma") == 0,
        "bad gamma named switching.gamma");
  st = pmsm_smc_update(&smc2, &ref, &m, &out);
  check(st == PMSM_STATUS_NOT_INITIALIZED && out.iq_ref == 0.0f && (out.fault & PMSM_FAULT_API),
        "update after a failed init: status, 0 A");

  /* NULL pointers: statuses, never a crash. */
  r = pmsm_smc_init(NULL, &cfg, 1e-4f);
  check(r.status == PMSM_STATUS_NULL_POINTER && strcmp(pmsm_field_name(r.field), "storage") == 0,
        "NULL storage named");
  check(pmsm_smc_update(&smc, NULL, &m, &out) == PMSM_STATUS_NULL_POINTER, "NULL reference");

  /* The PID baseline through the same API: P = K_P e = 200 A for e = 1 rad. */
  PmsmPid pid;
  PmsmPidConfig pc = pmsm_pid_config_paper();
  pmsm_pid_init(&pid, &pc, 1e-4f);
  PmsmMeasurement zero = {0.0f, 0.0f, 0, 0.0f, 0.0f};
  pmsm_pid_update(&pid, &ref, &zero, &out);
  check(out.p == 200.0f, "PID P term = 200 A");

  printf("%d passed, %d failed\n", passed, failed);
  return failed == 0 ? 0 : 1;
}

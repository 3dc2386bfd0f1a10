/* fmi2CallbackLogger trampoline: formats the printf-style message and hands it to a Rust sink. */
#include <stdarg.h>
#include <stdio.h>

typedef void (*fmu_master_sink)(void *ctx, const char *instance, int status, const char *category,
                                const char *message);

/* What the master passes as fmi2ComponentEnvironment. */
struct fmu_master_env {
    fmu_master_sink sink;
    void *ctx;
};

void fmu_master_logger(void *env, const char *instance, int status, const char *category,
                       const char *fmt, ...) {
    char buffer[8192];
    va_list ap;
    struct fmu_master_env *e = (struct fmu_master_env *)env;
    if (e == NULL || e->sink == NULL || fmt == NULL) return;
    va_start(ap, fmt);
    vsnprintf(buffer, sizeof buffer, fmt, ap);
    va_end(ap);
    e->sink(e->ctx, instance ? instance : "", status, category ? category : "", buffer);
}

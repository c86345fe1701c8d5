/* gc_plugin: one plugin instance, the motion chain behind the host ABI (include/gustcue/gustcue.h).
 * gustcue.c exports these as the gustcue_api table. */
#ifndef GC_PLUGIN_H
#define GC_PLUGIN_H

#include <stddef.h>

#include "gustcue/gustcue.h"

gustcue_plugin *gc_plugin_create(const char *conf_path, char *err, size_t err_len);
int gc_plugin_frame(gustcue_plugin *p, const gustcue_frame_in *in, gustcue_frame_out *out);
void gc_plugin_destroy(gustcue_plugin *p);

/* For tests and tools: called after every motion step with that step's output (NULL to remove).
 * The callback runs inside frame(), so it must be real-time safe where that matters. */
typedef void (*gc_step_observer)(void *user, const gustcue_frame_out *step_out);
void gc_plugin_set_observer(gustcue_plugin *p, gc_step_observer fn, void *user);

/* The motion step, s (1 / [motion] rate_hz). */
double gc_plugin_step_s(const gustcue_plugin *p);

#endif

/*
 * The Sharp IR rangers' voltage-to-distance curves, one table per model, read off
 * the datasheets' typical "analog output voltage vs distance to reflective object"
 * curves (white paper, 90 % reflectance).  Plain C: the firmware converts ADC codes
 * with it, the native tests check it, the simavr harness turns the body's distances
 * into the voltages the ADC sees with the same tables.
 */
#ifndef DPP_IR_H
#define DPP_IR_H
#include <stdint.h>
#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    uint16_t mm;
    uint16_t mv;
} ir_point_t;

typedef struct {
    const ir_point_t *pts;   /* increasing distance, decreasing voltage */
    uint8_t n;
    uint16_t min_mm, max_mm; /* the usable window: the first and last table points */
    uint16_t peak_mv;        /* the fold-back peak just inside the minimum range */
} ir_model_t;

extern const ir_model_t IR_MODELS[2];   /* IR_LONG (GP2Y0A02YK0F), IR_SHORT (GP2D120) */

/* A voltage (mV) -> a REPORT range slot: mm in the window, RANGE_NONE below the voltage
 * at the maximum range, RANGE_INVALID above the voltage at the minimum range (the
 * fold-back region, where a Sharp sensor's voltage is ambiguous). */
uint16_t ir_mm_from_mv(uint8_t kind, uint16_t mv);
/* An ADC code -> a range slot, taking the lowest voltage the code stands for, so
 * that quantisation errs on the far side (a reading never ends short of the object). */
uint16_t ir_mm_from_adc(uint8_t kind, uint16_t code);
/* The voltage a ranger puts out for a range slot (the simulated sensor). */
uint16_t ir_mv_from_mm(uint8_t kind, uint16_t mm);

#ifdef __cplusplus
}
#endif
#endif

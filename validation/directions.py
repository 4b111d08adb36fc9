"""Which way is better for every metric a gate may bound or compare with a baseline: the one
table ``validation.gates`` and ``validation.campaign.gates`` read.

``EITHER`` marks a metric with no better side: against a baseline, a change either way beyond
the tolerance fails: a filter's mean NEES (consistent near the state's dimension), the
pack's temperature at landing (too cold or too hot), a flight's duration (a shorter flight may be one that ended early, a
crash or a cut; a longer one a slower flight) and the iteration of the optimiser's last
improvement (an earlier one may be a search that stalled, a later one one that kept improving
within the same budget).
"""

LOWER, HIGHER, EITHER = "lower", "higher", "either"

# Which way is better, per metric: the one table every bound and baseline comparison reads.
# "*" is the report section of a single run ("plan", "flight") or a campaign's algorithm; a
# campaign's "mean_X" is the mean of its runs' X and goes X's way. The first match wins.
DIRECTIONS: dict[str, str] = {
    "*.cost": LOWER,
    "*.chosen_cost": LOWER,
    "*.chosen_length_m": LOWER,
    "*.cost_terms.*": LOWER,
    "*.length_m": LOWER,
    "*.plan_time_s": LOWER,
    "*.final_iteration": EITHER,
    "*.nfev": LOWER,
    "*.duration_s": EITHER,
    "*.flight_time_s": EITHER,
    "*.min_terrain_clearance_m": HIGHER,
    "*.min_obstacle_clearance_m": HIGHER,
    "*.max_altitude_amsl_m": LOWER,
    "*.max_path_pitch_deg": LOWER,
    "*.max_path_turn_deg": LOWER,
    "*.max_tilt_deg": LOWER,
    "*.max_body_rate_deg_s": LOWER,
    "*.max_yaw_rate_deg_s": LOWER,
    "*.max_climb_mps": LOWER,
    "*.max_descent_mps": LOWER,
    "*.max_cross_track_m": LOWER,
    "*.rms_cross_track_m": LOWER,
    "*.motor_saturation_frac": LOWER,
    "*.tilt_limit_frac": LOWER,
    "*.thrust_limit_frac": LOWER,
    "*.wall_time_s": LOWER,
    "*.real_time_factor": HIGHER,
    "*.energy_used_Wh": LOWER,
    "*.battery_remaining_frac": HIGHER,
    "*.min_battery_voltage_V": HIGHER,
    "*.flyable_probability": HIGHER,
    "*.rms_position_error_m": LOWER,
    "*.max_horizontal_error_m": LOWER,
    "*.max_vertical_error_m": LOWER,
    "*.rms_velocity_error_mps": LOWER,
    "*.max_attitude_error_deg": LOWER,
    "*.nees_in_bounds_frac": HIGHER,
    "*.nees_mean": EITHER,  # near the state's dimension is consistent: off either way is not
    "*.battery_temperature_c": EITHER,  # a pack too cold or too hot
    "*.violation": LOWER,
    "*.failure_rate": LOWER,
    "*.feasible_rate": HIGHER,
    "*.feasible_before_repair_rate": HIGHER,  # the optimiser's own, before the repair
    "*.repaired_rate": LOWER,
    "*.repair_nfev": LOWER,
    "*.repair_time_s": LOWER,
    "*.manoeuvre_ok_rate": HIGHER,
    "*.flyable_rate": HIGHER,
    "*.flyable_first_rate": HIGHER,
    "*.attempts": LOWER,
}

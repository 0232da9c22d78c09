# Spatiotemporal parameters of one stride of one side, heel strike to next heel strike.
std_msgs/Header header          # stamp = heel strike that closes the stride
string subject
string condition
uint8 side                      # GaitEvent.SIDE_LEFT / SIDE_RIGHT
float64 stride_time_s           # [s]
float64 stance_time_s           # [s]
float64 swing_time_s            # [s]
float64 stance_percent          # stance as % of the gait cycle
float64 heel_off_percent        # heel-off as % of the gait cycle (NaN if unknown)
float64 stride_length_m         # [m] (NaN without markers)
float64 step_length_m           # [m] (NaN without markers)
float64 speed_m_s               # [m/s] (NaN without markers)

# A gait event; header.stamp is the time the event happened (not when it was detected).

std_msgs/Header header

uint8 SIDE_LEFT = 0
uint8 SIDE_RIGHT = 1
uint8 side

uint8 HEEL_STRIKE = 0
uint8 FOOT_FLAT = 1       # forefoot/toe strike after heel strike
uint8 HEEL_OFF = 2
uint8 TOE_OFF = 3
uint8 TOE_STRIKE = 4      # initial contact with the forefoot (no heel strike)
uint8 TOE_JOINT_OFF = 5   # MTP leaves the ground, toe tip still loaded
uint8 type

uint8 SOURCE_FORCE_PLATE = 0
uint8 SOURCE_MARKERS = 1
uint8 SOURCE_SIMULATION = 2
uint8 source

string source_id          # e.g. force plate name or marker set
float64 confidence        # [0, 1]

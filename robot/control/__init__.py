"""Control laws and estimators of the three seeds: pure functions of sensor readings, setpoints and
their own state. They use the nominal parameters and never see the plant's ground truth."""

"""Model files (SDF) of gest-drake, loaded by package://gest_drake/ URLs; see gest_drake.robot.models."""

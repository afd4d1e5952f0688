"""Neural-network pieces shared by the policies: observation encoders and action heads."""

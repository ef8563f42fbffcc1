"""The live view: a read-only web page of the rig, the prediction and the campaign, served by the running command."""

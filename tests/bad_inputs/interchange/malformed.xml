<?xml version="1.0"?>
<LandXML><Units>

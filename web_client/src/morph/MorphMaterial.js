// A ShaderMaterial that evaluates every merged vertex's cubic Bezier on the GPU:
//   B(t) = (1-t)^3 P0 + 3(1-t)^2 t P1 + 3(1-t) t^2 P2 + t^3 P3
// with P0 = `position` (on A), P1 = `control1`, P2 = `control2`, P3 = `positionB`, and
// t = easing( clamp( (time - start) / (end - start) ) ) from the vertex's `timing` (start, end).
// Shading is flat from screen-space derivatives, so no normals need to be streamed.

import { Color, DoubleSide, ShaderMaterial, Vector4 } from 'three';
import { EASING_MODES } from './bezier.js';

export const MORPH_GLSL = /* glsl */ `
float pm_easeCubicX( float s, vec4 c ) {
	float r = 1.0 - s;
	return 3.0 * r * r * s * c.x + 3.0 * r * s * s * c.z + s * s * s;
}
float pm_easeCubicY( float s, vec4 c ) {
	float r = 1.0 - s;
	return 3.0 * r * r * s * c.y + 3.0 * r * s * s * c.w + s * s * s;
}
float pm_ease( float u, int mode, vec4 c ) {
	u = clamp( u, 0.0, 1.0 );
	if ( mode == 1 ) return u * u * ( 3.0 - 2.0 * u );
	if ( mode == 2 ) {
		float lo = 0.0, hi = 1.0;
		for ( int i = 0; i < 24; i ++ ) {
			float s = 0.5 * ( lo + hi );
			if ( pm_easeCubicX( s, c ) < u ) lo = s; else hi = s;
		}
		return clamp( pm_easeCubicY( 0.5 * ( lo + hi ), c ), 0.0, 1.0 );
	}
	return u;
}
vec3 pm_bezier( vec3 p0, vec3 p1, vec3 p2, vec3 p3, float t ) {
	float s = 1.0 - t;
	return s * s * s * p0 + 3.0 * s * s * t * p1 + 3.0 * s * t * t * p2 + t * t * t * p3;
}
`;

const vertexShader = /* glsl */ `
attribute vec3 control1;
attribute vec3 control2;
attribute vec3 positionB;
attribute vec2 timing;
uniform float uTime;
uniform int uEasingMode;
uniform vec4 uEasing;
uniform float uUseTiming;
varying vec3 vViewPosition;
${ MORPH_GLSL }
void main() {
	vec2 window = uUseTiming > 0.5 ? timing : vec2( 0.0, 1.0 );
	float span = window.y - window.x;
	float u = span > 0.0 ? ( uTime - window.x ) / span : step( window.y, uTime );
	float t = pm_ease( u, uEasingMode, uEasing );
	vec3 p = pm_bezier( position, control1, control2, positionB, t );
	vec4 mv = modelViewMatrix * vec4( p, 1.0 );
	vViewPosition = - mv.xyz;
	gl_Position = projectionMatrix * mv;
}
`;

const fragmentShader = /* glsl */ `
uniform vec3 uColor;
uniform float uOpacity;
varying vec3 vViewPosition;
void main() {
	vec3 n = normalize( cross( dFdx( vViewPosition ), dFdy( vViewPosition ) ) );
	vec3 l = normalize( vec3( 0.3, 0.5, 1.0 ) );
	float diffuse = abs( dot( n, l ) );
	vec3 c = uColor * ( 0.28 + 0.72 * diffuse );
	gl_FragColor = vec4( c, uOpacity );
}
`;

export class MorphMaterial extends ShaderMaterial {

	constructor( { color = 0xcccccc, time = 0 } = {} ) {

		super( {
			uniforms: {
				uTime: { value: time },
				uEasingMode: { value: 0 },
				uEasing: { value: new Vector4( 0.25, 0.1, 0.25, 1 ) },
				uUseTiming: { value: 0 },
				uColor: { value: new Color( color ) },
				uOpacity: { value: 1 },
			},
			vertexShader,
			fragmentShader,
			side: DoubleSide,
		} );
		this.isMorphMaterial = true;

	}

	setTime( t ) {

		this.uniforms.uTime.value = t;
		return this;

	}

	/** easing: { mode: 'linear' | 'smoothstep' | 'cubic-bezier', params: [x1, y1, x2, y2] } */
	setEasing( easing ) {

		const mode = EASING_MODES[ easing.mode ];
		if ( mode === undefined ) throw new Error( 'MorphMaterial: unknown easing mode "' + easing.mode + '"' );
		this.uniforms.uEasingMode.value = mode;
		if ( easing.params ) this.uniforms.uEasing.value.fromArray( easing.params );
		return this;

	}

	setUseTiming( on ) {

		this.uniforms.uUseTiming.value = on ? 1 : 0;
		return this;

	}

	setColor( color ) {

		this.uniforms.uColor.value.set( color );
		return this;

	}

}

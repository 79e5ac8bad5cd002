// A ShaderMaterial that evaluates every merged vertex's cubic Bezier on the GPU:
//   B(t) = (1-t)^3 P0 + 3(1-t)^2 t P1 + 3(1-t) t^2 P2 + t^3 P3
// with P0 = `position` (on A), P1 = `control1`, P2 = `control2`, P3 = `positionB`, and
// t = easing( clamp( (time - start) / (end - start) ) ) from the vertex's `timing` (start, end).
// Shading is flat from screen-space derivatives, so no normals need to be streamed.
// KeyframeMaterial (below) draws keyframed patches (payload format 3, keyframes.js) instead.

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
#ifdef PM_NORMALS
varying vec3 vNormal;
#endif
void main() {
#ifdef PM_NORMALS
	vec3 n = normalize( vNormal );
#else
	vec3 n = normalize( cross( dFdx( vViewPosition ), dFdy( vViewPosition ) ) );
#endif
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

// Keyframed patches (format 3): p = (1 - t) P0 + t P3 + (1 - u) offset_k + u offset_{k+1} with the
// offsets of the segment's two keys as attributes `keyLo`, `keyHi` (MorphPatches gathers them when
// t enters another segment) and u the position inside it. No timing window and no easing: the
// keys have them baked in. With normals on A and B and the rotation vector A -> B (PM_NORMALS):
// n(t) = normalize( (1 - t) Rot( t r ) n_a + t Rot( (t - 1) r ) n_b ), shaded smooth.
export const KEYFRAME_GLSL = /* glsl */ `
vec3 pm_rotate( vec3 w, vec3 v ) {
	float a = length( w );
	if ( a < 1e-8 ) return v;
	vec3 k = w / a;
	float c = cos( a ), s = sin( a );
	return v * c + cross( k, v ) * s + k * dot( k, v ) * ( 1.0 - c );
}
vec3 pm_keyframe_position( vec3 p0, vec3 p3, vec3 lo, vec3 hi, float t, float u ) {
	return mix( p0, p3, t ) + mix( lo, hi, u );
}
`;

const keyframeVertexShader = /* glsl */ `
attribute vec3 positionB;
attribute vec3 keyLo;
attribute vec3 keyHi;
uniform float uTime;
uniform float uSegmentU;
varying vec3 vViewPosition;
#ifdef PM_NORMALS
attribute vec3 normalA;
attribute vec3 normalB;
attribute vec3 rotation;
varying vec3 vNormal;
#endif
${ KEYFRAME_GLSL }
void main() {
	vec3 p = pm_keyframe_position( position, positionB, keyLo, keyHi, uTime, uSegmentU );
#ifdef PM_NORMALS
	vec3 n = ( 1.0 - uTime ) * pm_rotate( uTime * rotation, normalA ) + uTime * pm_rotate( ( uTime - 1.0 ) * rotation, normalB );
	float len = length( n );
	vNormal = normalMatrix * ( len > 1e-12 ? n / len : normalA );
#endif
	vec4 mv = modelViewMatrix * vec4( p, 1.0 );
	vViewPosition = - mv.xyz;
	gl_Position = projectionMatrix * mv;
}
`;

export class KeyframeMaterial extends ShaderMaterial {

	/** normals: the patch has normal_a, normal_b and rotation (smooth shading), else flat. */
	constructor( { color = 0xcccccc, normals = false } = {} ) {

		super( {
			uniforms: {
				uTime: { value: 0 },
				uSegmentU: { value: 0 },
				uColor: { value: new Color( color ) },
				uOpacity: { value: 1 },
			},
			defines: normals ? { PM_NORMALS: '' } : {},
			vertexShader: keyframeVertexShader,
			fragmentShader,
			side: DoubleSide,
		} );
		this.isMorphMaterial = true;
		this.isKeyframeMaterial = true;

	}

	/** t: the morph time; u: where t lies between the two keys whose offsets keyLo, keyHi hold. */
	setTime( t, u = 0 ) {

		this.uniforms.uTime.value = t;
		this.uniforms.uSegmentU.value = u;
		return this;

	}

	/** Easing is baked into the keys (the server applies the job's easing): nothing to do. */
	setEasing() {

		return this;

	}

	setUseTiming() {

		return this;

	}

	setColor( color ) {

		this.uniforms.uColor.value.set( color );
		return this;

	}

}
